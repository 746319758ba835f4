#!/usr/bin/env bash
# ThreadSanitizer job: builds the tree without LibTorch under -fsanitize=thread, runs the unit
# tests that start threads (ParallelFor, depth stages and engine, synthetic rendering, pipeline)
# and a short `skysweep run --full` on a small synthetic flight with 4 worker threads. Any data
# race fails the job (TSAN_OPTIONS halt_on_error=1).
#   scripts/test-tsan.sh [BUILD_DIR] [JOBS]        (make test-tsan)
set -euo pipefail
build=${1:-build-tsan}
jobs=${2:-$(nproc)}
start=$(date +%s)

cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSKYSWEEP_WITH_TORCH=OFF \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="${SANITIZE_CXX_FLAGS:--O1 -g1 -DNDEBUG}" \
  -DSKYSWEEP_BUILD_BENCHMARKS=OFF -DSKYSWEEP_SANITIZE=thread > "$build.configure.log" 2>&1 ||
  { cat "$build.configure.log"; exit 1; }
tests=(core_test depth_stages_test depth_engine_test synth_test synth_flight_test pipeline_test)
cmake --build "$build" -j "$jobs" --target skysweep "${tests[@]}"

export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$PWD/scripts/tsan.supp ${TSAN_OPTIONS:-}"
regex="^($(IFS='|'; echo "${tests[*]}"))\$"
(cd "$build" && ctest --output-on-failure -j "$jobs" -R "$regex")

out="$build/tsan-run"
rm -rf "$out"
"$build/bin/skysweep" synth flight --seed 3 --frames 6 --width 320 --height 180 --out "$out/flight"
"$build/bin/skysweep" run --sparse "$out/flight/sparse" --images "$out/flight/images" \
  --out "$out/run" --full --threads 4 --planes 32 --no-report
echo "test-tsan: no data race found ($(( $(date +%s) - start )) s)"
