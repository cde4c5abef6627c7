#!/usr/bin/env bash
# Quick start, command 2: install what is missing, build in Release, run the whole test suite
# (the Python module's tests included), then check the library as others use it: install it
# into a temporary prefix and build and run examples/cpp against it, and configure and build
# core and filters with every optional part off, which must need Eigen alone.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/setup.sh"
"$here/scripts/build.sh"
build=${AFCKF_BUILD_DIR:-$here/build}
jobs=${AFCKF_JOBS:-$(nproc)}
(cd "$build" && ctest --output-on-failure -j "$jobs" "$@")

scratch=$(mktemp -d "${TMPDIR:-/tmp}/afckf-test.XXXXXX")
trap 'rm -rf "$scratch"' EXIT

echo "== install into a temporary prefix and build examples/cpp against it"
cmake --install "$build" --prefix "$scratch/prefix" >/dev/null
echo "install tree: $(du -sh "$scratch/prefix" | cut -f1)"
cmake -S "$here/examples/cpp" -B "$scratch/example" -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_PREFIX_PATH="$scratch/prefix" >/dev/null
cmake --build "$scratch/example" -j "$jobs" >/dev/null
"$scratch/prefix/bin/afckf" simulate --scenario damaged-rotor --seed 1 --duration 10 --out "$scratch/flight.csv" >/dev/null
"$scratch/example/compare_filters" "$scratch/flight.csv" madgwick afckf
python=$(sed -n 's/^Python_EXECUTABLE:[A-Z]*=//p' "$build/CMakeCache.txt")
if [[ -n "$python" && -d "$scratch/prefix/lib/python3/dist-packages" ]]; then
  echo "== the installed Python module"
  PYTHONPATH="$scratch/prefix/lib/python3/dist-packages" "$python" "$here/python/examples/quickstart.py" "$scratch/flight.csv"
fi

echo "== core and filters with every optional part off (Eigen alone)"
disabled=()
for p in HDF5 Ceres NLopt benchmark Boost nlohmann_json Catch2 pybind11 Python Python3; do
  disabled+=("-DCMAKE_DISABLE_FIND_PACKAGE_$p=ON")
done
start=$(date +%s)
cmake -S "$here" -B "$scratch/minimal" --no-warn-unused-cli -DCMAKE_BUILD_TYPE=Release "${disabled[@]}" \
      -DAFCKF_BUILD_IO=OFF -DAFCKF_BUILD_SIM=OFF -DAFCKF_BUILD_IDENTIFICATION=OFF -DAFCKF_BUILD_TUNING=OFF \
      -DAFCKF_BUILD_BENCH=OFF -DAFCKF_BUILD_TOOLS=OFF -DAFCKF_BUILD_TESTS=OFF -DAFCKF_BUILD_PYTHON=OFF >/dev/null
cmake --build "$scratch/minimal" -j "$jobs" >/dev/null
echo "minimal configure + build: $(( $(date +%s) - start )) s"
