#!/usr/bin/env bash
# Installs the Debian packages afckf needs, only those missing; a no-op when all are present.
#   scripts/setup.sh          what the build, the tests and CI need
#   scripts/setup.sh --fuzz   also the optional group of scripts/fuzz.sh: clang-14 with its
#                             sanitizer and libFuzzer runtimes (not needed by CI)
set -euo pipefail

# python3-venv and python3-wheel: scripts/test_pip_install.sh's `pip install` of the module into
# a fresh environment (python3-venv brings each environment its pip and setuptools; setuptools'
# wheel build needs the wheel package, which the environment sees from the system's).
packages=(cmake g++ make libeigen3-dev libceres-dev libnlopt-cxx-dev libbenchmark-dev catch2
          libboost-program-options-dev libhdf5-dev gnuplot-nox nlohmann-json3-dev
          pybind11-dev python3-dev python3-numpy python3-pytest python3-venv python3-wheel)
if [[ ${1:-} == --fuzz ]]; then
  packages+=(clang-14 libclang-rt-14-dev libfuzzer-14-dev)
elif [[ $# -gt 0 ]]; then
  echo "usage: scripts/setup.sh [--fuzz]" >&2
  exit 2
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [[ ${#missing[@]} -eq 0 ]]; then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi
echo "setup: missing packages: ${missing[*]}"
if [[ $(id -u) -ne 0 ]]; then
  if command -v sudo >/dev/null 2>&1; then SUDO=sudo; else
    echo "setup: error: installing needs root; run as root or install by hand:" >&2
    echo "  apt-get update && apt-get install -y ${missing[*]}" >&2
    exit 1
  fi
else
  SUDO=
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
