#!/usr/bin/env bash
# Installs what fbrl needs from Debian 12's packages. Idempotent: when every package is already
# installed it does nothing (and needs no network). Run as root.
set -euo pipefail

packages=(
  cmake ninja-build g++ git
  libeigen3-dev libboost-dev libtbb-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev libpugixml-dev
  gnuplot-nox
  pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib
)
if [[ "${1:-}" == "--dev" ]]; then
  # Tools of the CI: formatting check, the clang build of the fuzzers, Slurm with munge for the
  # test cluster of tests/slurm (no service is started or configured by installing them), and
  # Doxygen for the API reference (the `docs` target).
  packages+=(clang clang-format libclang-rt-14-dev slurm-wlm munge doxygen)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "fbrl: installing ${missing[*]}" >&2
  if [[ $(id -u) -ne 0 ]]; then
    echo "fbrl: missing packages and not root: run as root or install: ${missing[*]}" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
