#!/usr/bin/env bash
# Quick start, command 2: install what is missing, build in Release, run the whole test suite
# (the Python module's tests included), then check the library as others use it: install it
# into a temporary prefix and build and run examples/cpp against it, and configure and build
# core and filters with every optional part off, which must need Eigen alone.
#
#   scripts/test.sh [CTEST ARGS]              Release build in build/ (or $AFCKF_BUILD_DIR)
#   scripts/test.sh --sanitize [CTEST ARGS]   AddressSanitizer + UndefinedBehaviorSanitizer
#       build (AFCKF_SANITIZE=ON, RelWithDebInfo) in build-sanitize/ (or
#       $AFCKF_SANITIZE_BUILD_DIR), suite only; every test runs with ASAN_OPTIONS/UBSAN_OPTIONS
#       set so that any report, a leak included, ends its process with an error and fails the
#       test. The Python module is left out there: an ASan-instrumented module cannot be
#       imported by an uninstrumented interpreter.
#
# CTEST ARGS go to ctest as they are, e.g. `-R csv` or `-LE slow`.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
jobs=${AFCKF_JOBS:-$(nproc)}
"$here/scripts/setup.sh"
if [[ ${1:-} == --sanitize ]]; then
  shift
  build=${AFCKF_SANITIZE_BUILD_DIR:-$here/build-sanitize}
  # RelWithDebInfo: the optimised code the suite is written for (its timings and iteration
  # counts), with line numbers in the reports.
  cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAFCKF_SANITIZE=ON -DAFCKF_BUILD_PYTHON=OFF >/dev/null
  cmake --build "$build" -j "$jobs"
  export ASAN_OPTIONS=halt_on_error=1:detect_leaks=1:strict_string_checks=1:check_initialization_order=1:detect_stack_use_after_return=1
  export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
  cd "$build"
  exec ctest --output-on-failure -j "$jobs" "$@"
fi

build=${AFCKF_BUILD_DIR:-$here/build}
"$here/scripts/build.sh"
(cd "$build" && ctest --output-on-failure -j "$jobs" "$@")

echo "== sizes: source files over 600 lines, functions of experiments/ and tuning/ over 80 lines"
# The checker's own tests first, then the check: a file or function over the limit fails.
/usr/bin/python3 "$here/scripts/test_check_sizes.py"
/usr/bin/python3 "$here/scripts/check_sizes.py"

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
if [[ -n "$python" ]]; then
  echo "== pip install of the Python module into a fresh environment, offline"
  AFCKF_PYTHON="$python" AFCKF_JOBS="$jobs" "$here/scripts/test_pip_install.sh"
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

echo "== the minimal core and filters link none of the command line's output machinery"
# afckf::output (core/output/) holds the atomic replace (renameat2), the folder listing of the
# signal-safe cleanup (the getdents64 system call, through syscall), the signal handlers and
# the checked writers. A program that links only core and filters must not pull any of it in:
# neither a reference to those system calls nor a symbol of that code may be in their archives.
forbidden_libc='renameat2|syscall|getdents64|sigaction|signal|sigprocmask|sigemptyset|sigaddset|raise|pause|flock|fdopendir|readdir|readdir64'
forbidden_afckf='write_file_atomic|write_csv_trial|write_estimates_csv|write_calibration_ini|check_output_file|check_output_directory|move_file_into_place|make_output_folder|install_output_cleanup_handlers|registered_temporaries|StagingDirectory|OutputDirectory'
found=0
for lib in "$scratch/minimal/core/libafckf_core.a" "$scratch/minimal/filters/libafckf_filters.a"; do
  [[ -f $lib ]] || { echo "missing $lib" >&2; exit 1; }
  # The symbol names, defined and undefined, without nm's address and type columns.
  names=$(nm -C "$lib" | sed -E 's/^[0-9a-fA-F]* *[A-Za-z] //')
  hits=$(grep -E "^($forbidden_libc)(@.*)?\$|^afckf::($forbidden_afckf)(\(|::)" <<<"$names" | sort -u || true)
  echo "$(basename "$lib"): $(wc -l <<<"$names") symbol lines checked"
  if [[ -n $hits ]]; then
    echo "$(basename "$lib") references the output machinery:" >&2
    sed 's/^/  /' <<<"$hits" >&2
    found=1
  fi
done
echo "checked for: $forbidden_libc (the system), afckf::{$forbidden_afckf} (afckf::output)"
(( found == 0 )) || { echo "core or filters link afckf::output's code (move it to core/output/)" >&2; exit 1; }
