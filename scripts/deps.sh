#!/usr/bin/env bash
# Installs the Debian 12 packages hsac builds, tests and benchmarks with. Idempotent: quiet and
# fast when everything is present, apt-get only for what is missing.
set -euo pipefail
pkgs=(build-essential cmake ninja-build pkg-config clang-format
      libeigen3-dev libtbb-dev libxsimd-dev xtl-dev libbox2d-dev catch2 libbenchmark-dev
      libxsmm-dev libopenblas-dev libssl-dev nlohmann-json3-dev
      libonnx-dev libprotobuf-dev python3-onnx python3-numpy
      openmpi-bin libopenmpi-dev)  # MPI sweeps (dist/, HSAC_MPI) and their test
missing=()
for p in "${pkgs[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "deps: installing ${missing[*]}" >&2
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
