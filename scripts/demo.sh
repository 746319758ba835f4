#!/usr/bin/env bash
# The main job on the bundled default: a synthetic oblique flight over a procedural town,
# processed by `skysweep run --compare-full` with the shipped detector.
#   scripts/demo.sh [BUILD_DIR]      (make demo calls it after building)
set -euo pipefail
build=${1:-build}
bin="$build/bin/skysweep"
out=${SKYSWEEP_DEMO_OUT:-demo-out}
[[ -x $bin ]] || { echo "demo: $bin not built (run make build)"; exit 1; }

start=$(date +%s%N)
echo "demo: rendering a 9-frame oblique flight (960x540) into $out/flight"
"$bin" synth flight --seed 1 --frames 9 --width 960 --height 540 --out "$out/flight"

run_args=(--sparse "$out/flight/sparse" --images "$out/flight/images" --out "$out/run"
          --key-every 2 --threads 2)
if "$bin" --version | grep -q "detector: libtorch"; then
  run_args+=(--compare-full)
else
  echo "demo: this build has no detector (SKYSWEEP_WITH_TORCH=OFF): full-image depth only"
  run_args+=(--full)
fi
echo "demo: $bin run ${run_args[*]}"
"$bin" run "${run_args[@]}"
end=$(date +%s%N)
echo "demo: finished in $(( (end - start) / 1000000 )) ms. Report: $out/run/report.html"
