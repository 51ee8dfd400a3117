#!/usr/bin/env bash
# Installs every Debian 12 package magrec needs to build, test, benchmark and plot.
# Idempotent: apt-get skips what is already installed. Needs root (or sudo).
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libceres-dev libboost-dev libboost-math-dev
  libcli11-dev nlohmann-json3-dev libfmt-dev libtomlplusplus-dev
  libgtest-dev libgmock-dev libbenchmark-dev liberfa-dev libssl-dev
  python3 python3-numpy python3-matplotlib python3-sgp4 python3-skyfield python3-scipy python3-astropy
  clang libclang-rt-14-dev clang-format
  pybind11-dev python3-dev python3-pytest
  # examples/notebook.ipynb, executed by the tests: nbconvert with the Python kernel, pandas tables.
  python3-nbconvert python3-ipykernel python3-pandas
  libopenmpi-dev openmpi-bin
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

# Skip the network round trip when everything is already present (make test runs this every time).
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends "${missing[@]}"
