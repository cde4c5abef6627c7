#!/usr/bin/env bash
# Quick start, command 2: install what is missing, build in Release, run the whole test suite.
#
#   scripts/test.sh [CTEST ARGS]              Release build in build/ (or $AFCKF_BUILD_DIR)
#   scripts/test.sh --sanitize [CTEST ARGS]   AddressSanitizer + UndefinedBehaviorSanitizer
#       build (AFCKF_SANITIZE=ON, RelWithDebInfo) in build-sanitize/ (or
#       $AFCKF_SANITIZE_BUILD_DIR); every test runs with ASAN_OPTIONS/UBSAN_OPTIONS set so that
#       any report, a leak included, ends its process with an error and fails the test.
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
  cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAFCKF_SANITIZE=ON >/dev/null
  cmake --build "$build" -j "$jobs"
  export ASAN_OPTIONS=halt_on_error=1:detect_leaks=1:strict_string_checks=1:check_initialization_order=1:detect_stack_use_after_return=1
  export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
else
  build=${AFCKF_BUILD_DIR:-$here/build}
  "$here/scripts/build.sh"
fi
cd "$build"
ctest --output-on-failure -j "$jobs" "$@"
