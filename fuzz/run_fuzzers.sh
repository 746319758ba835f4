#!/usr/bin/env bash
# Runs every fuzz target of BUILD_DIR for SECONDS each (default 60), starting from the committed
# seeds in fuzz/corpus/<target>/ plus what earlier runs found (BUILD_DIR/corpus/<target>/).
# Prints one line per target: seconds, executions, coverage (cov: edges) and features (ft:), and
# the crash files libFuzzer wrote (BUILD_DIR/crashes/<target>/). Exit status 1 when any crashed.
#   fuzz/run_fuzzers.sh build-fuzz 60 [target ...]
set -uo pipefail

build=${1:-build-fuzz}
seconds=${2:-60}
shift $(( $# >= 2 ? 2 : $# ))
src=$(cd "$(dirname "$0")" && pwd)
targets=("$@")
if [[ ${#targets[@]} -eq 0 ]]; then
  for f in "$build"/fuzz/fuzz_*; do [[ -x $f ]] && targets+=("$(basename "$f")"); done
fi

# The targets hand their input to the readers as files: keep them in memory when possible, in a
# folder of this run that is removed at the end.
base=/tmp
if [[ -d /dev/shm && -w /dev/shm ]]; then base=/dev/shm; fi
TMPDIR=$(mktemp -d "$base/skysweep-fuzz.XXXXXX")
export TMPDIR
trap 'rm -rf "$TMPDIR"' EXIT

status=0
printf "%-22s %8s %12s %8s %8s  %s\n" target seconds execs cov ft crashes
for t in "${targets[@]}"; do
  corpus="$build/corpus/$t"
  crashes="$build/crashes/$t"
  mkdir -p "$corpus" "$crashes"
  log="$build/fuzz-$t.log"
  extra=()
  slice=$seconds
  rss=2048
  # libcitygml leaks what it built of a document whose parse fails (about 40 KB an input; it is
  # suppressed in lsan.supp): libFuzzer's leak check after such inputs would stop the process for
  # most of them (5 inputs/s), and the leaked memory would reach -rss_limit_mb within a minute.
  # So this target runs in slices of 5 s, continuing from the corpus, with LeakSanitizer's check
  # at the end of each slice instead, and room for a slice's leaks (1772 MB seen).
  if [[ $t == fuzz_city_gml ]]; then extra=(-detect_leaks=0); slice=5; rss=4096; fi
  : > "$log"
  rc=0
  left=$seconds
  total_execs=0
  while [[ $rc -eq 0 && $left -gt 0 ]]; do
    run=$(( left < slice ? left : slice ))
    ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=0} \
    UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1} \
    LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$src/lsan.supp} \
      "$build/fuzz/$t" "$corpus" "$src/corpus/$t" -max_total_time="$run" -print_final_stats=1 \
        -rss_limit_mb="$rss" -timeout=25 -artifact_prefix="$crashes/" "${extra[@]}" >> "$log" 2>&1
    rc=$?
    n=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    total_execs=$(( total_execs + ${n:-0} ))
    left=$(( left - run ))
  done
  execs=$total_execs
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  found=$(find "$crashes" -type f | wc -l)
  printf "%-22s %8s %12s %8s %8s  %s\n" "$t" "$seconds" "${execs:-?}" "${cov:-?}" "${ft:-?}" "$found"
  if [[ $rc -ne 0 || $found -ne 0 ]]; then
    status=1
    echo "  $t: exit $rc, see $log"
  fi
done
exit $status
