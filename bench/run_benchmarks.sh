#!/usr/bin/env bash
# Runs the skysweep benchmarks of a build: bench/run_benchmarks.sh BUILD_DIR [benchmark args].
# Prints Google Benchmark's table and a summary with the ratios against the targets.
set -euo pipefail
build_dir="${1:-build}"
shift || true
bin="${build_dir}/bench/depth_benchmark"
if [[ ! -x "${bin}" ]]; then
  echo "run_benchmarks.sh: ${bin} not found (build with -DSKYSWEEP_BUILD_BENCHMARKS=ON: cmake --build ${build_dir} --target depth_benchmark)" >&2
  exit 1
fi
"${bin}" "$@"
# Stage kernels: optimized vs scalar reference (speed-ups), when built.
stages="${build_dir}/src/depth/depth_stages_benchmark"
if [[ -x "${stages}" ]]; then
  echo
  "${stages}"
fi
