#!/usr/bin/env bash
# Installs the Debian 12 packages skysweep needs. Idempotent: does nothing when all
# are present and runs `apt-get update` only when something is missing.
#   SKYSWEEP_WITH_TORCH=OFF scripts/install-deps.sh   skips LibTorch (detector off).
#   scripts/install-deps.sh --fuzz                     only what `make fuzz` adds: clang 14 and its
#                                                      runtimes (libFuzzer, ASan, UBSan).
set -euo pipefail

packages=(
  build-essential cmake pkg-config git clang-format-14 ccache
  libopencv-dev libopencv-contrib-dev
  libeigen3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev libpugixml-dev libtbb-dev
  libtinyobjloader-dev libcitygml-dev
  python3 python3-numpy python3-dev pybind11-dev python3-pytest python3-dask python3-distributed
  python3-torch python3-torchvision
)
if [[ "${1:-}" == "--fuzz" ]]; then
  packages=(clang-14 libclang-rt-14-dev)
elif [[ "${SKYSWEEP_WITH_TORCH:-ON}" != "OFF" ]]; then
  # libopenblas0-openmp: without it LibTorch's fully connected layers run ~50x slower.
  # zlib1g-dev: the CRC-32 of model-file records (src/detect/model_archive.cc).
  packages+=(libtorch-dev libopenblas0-openmp zlib1g-dev)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
