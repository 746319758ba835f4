#!/usr/bin/env bash
# Checks the installed CMake package as a user of the library sees it:
#   scripts/test-install.sh BUILD_DIR WORK_DIR
# installs BUILD_DIR into WORK_DIR/prefix, configures and builds examples/consumer against it
# (find_package(skysweep)), and runs the program (depth of a small synthetic flight).
set -euo pipefail
build=$1
work=$2
src=$(cd "$(dirname "$0")/.." && pwd)
rm -rf "$work"
cmake --install "$build" --prefix "$work/prefix" > "$work.install.log" 2>&1 || { cat "$work.install.log"; exit 1; }
for header in "$work"/prefix/include/skysweep/*/*.h; do
  if grep -q "opencv2/\|torch/" "$header"; then
    echo "test-install: public header $header includes OpenCV or LibTorch" >&2
    exit 1
  fi
done
cmake -S "$src/examples/consumer" -B "$work/consumer" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" > "$work.configure.log" 2>&1 || { cat "$work.configure.log"; exit 1; }
cmake --build "$work/consumer" -j 2 > "$work.build.log" 2>&1 || { cat "$work.build.log"; exit 1; }
"$work/consumer/depth_of_synthetic_flight"
