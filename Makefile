# skysweep: the two commands a user needs.
#   make demo   install missing Debian packages, build, run the main job on the bundled default
#   make test   install missing Debian packages, build, run the whole test suite (ctest)
# Other targets: make build | make test-fast (unit label only) | make test-sanitize (ASan+UBSan
# build of the unit tests, without LibTorch, in build-sanitize/) | make test-tsan (ThreadSanitizer
# build of the threaded tests and a short pipeline run, in build-tsan/) | make fuzz (libFuzzer
# targets in build-fuzz/, each run FUZZ_SECONDS, default 60) | make bench | make clean |
# make format / make format-check (clang-format-14, scripts/format.sh)
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=
CTEST_FLAGS ?=

.PHONY: all deps configure build test test-fast test-sanitize test-tsan fuzz demo bench clean format format-check

all: build

deps:
	@scripts/install-deps.sh

configure: deps
	@cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS) > $(BUILD_DIR).configure.log 2>&1 || \
	  { cat $(BUILD_DIR).configure.log; exit 1; }

build: configure
	@cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	@cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) $(CTEST_FLAGS)

test-fast: build
	@cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) -L unit $(CTEST_FLAGS)

# Sanitizer builds compile at -O1 with line tables only (-g1): 2.6x faster to compile than -O2 -g,
# and the reports keep file:line stacks.
SANITIZE_CXX_FLAGS ?= -O1 -g1 -DNDEBUG
export SANITIZE_CXX_FLAGS
SANITIZE_DIR ?= build-sanitize
test-sanitize: deps
	@cmake -S . -B $(SANITIZE_DIR) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSKYSWEEP_WITH_TORCH=OFF \
	  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$(SANITIZE_CXX_FLAGS)" \
	  -DSKYSWEEP_BUILD_BENCHMARKS=OFF -DSKYSWEEP_SANITIZE=address,undefined > $(SANITIZE_DIR).configure.log 2>&1 || \
	  { cat $(SANITIZE_DIR).configure.log; exit 1; }
	@cmake --build $(SANITIZE_DIR) -j $(JOBS)
	@cd $(SANITIZE_DIR) && ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 \
	  LSAN_OPTIONS=suppressions=$(CURDIR)/scripts/lsan.supp \
	  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ctest --output-on-failure -j $(JOBS) -L unit $(CTEST_FLAGS)

TSAN_DIR ?= build-tsan
test-tsan: deps
	@scripts/test-tsan.sh $(TSAN_DIR) $(JOBS)

FUZZ_DIR ?= build-fuzz
FUZZ_SECONDS ?= 60
fuzz: deps
	@scripts/install-deps.sh --fuzz
	@cmake -S . -B $(FUZZ_DIR) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
	  -DSKYSWEEP_WITH_TORCH=OFF -DSKYSWEEP_BUILD_TESTS=OFF -DSKYSWEEP_BUILD_BENCHMARKS=OFF \
	  -DSKYSWEEP_BUILD_FUZZERS=ON > $(FUZZ_DIR).configure.log 2>&1 || { cat $(FUZZ_DIR).configure.log; exit 1; }
	@cmake --build $(FUZZ_DIR) --target fuzzers -j $(JOBS)
	@fuzz/run_fuzzers.sh $(FUZZ_DIR) $(FUZZ_SECONDS)

demo: build
	@scripts/demo.sh $(BUILD_DIR)

bench: build
	@bench/run_benchmarks.sh $(BUILD_DIR)

format:
	@scripts/format.sh

format-check:
	@scripts/format.sh --check

clean:
	rm -rf $(BUILD_DIR) $(BUILD_DIR).configure.log $(SANITIZE_DIR) $(SANITIZE_DIR).configure.log \
	  $(TSAN_DIR) $(TSAN_DIR).configure.log $(FUZZ_DIR) $(FUZZ_DIR).configure.log
