#!/usr/bin/env bash
# Runs one of the README's shell examples (examples/first-hour/NAME.sh) as a reader would:
# in a fresh folder, with afckf on PATH and BROAD where scripts/get-broad.sh puts it, then
# checks that the files it names were written and are not empty.
#   run_example.sh SOURCE_DIR AFCKF_DIR BROAD_DIR NAME [FILE ...]
# An example that uses BROAD exits 77 (skipped) without the data, or fails under
# AFCKF_REQUIRE_BROAD_DATA=1.
set -uo pipefail
src=$1 bin=$2 broad=$3 name=$4
shift 4
# Only the examples that use BROAD need it.
if grep -q 'AFCKF_BROAD_DIR\|get-broad\|broad:' "$src/examples/first-hour/$name.sh" && [[ ! -f "$broad/trials.json" ]]; then
  echo "BROAD data absent ($broad)"
  [[ "${AFCKF_REQUIRE_BROAD_DATA:-}" == 1 ]] && exit 1
  exit 77
fi
work=$(mktemp -d)
trap 'cd /; rm -rf "$work"' EXIT
cd "$work" || exit 1
ln -s "$src/scripts" scripts  # the examples call scripts/get-broad.sh as from the repository
export PATH="$bin:$PATH"
export AFCKF_BROAD_SOURCE=$broad  # get-broad.sh copies the local BROAD instead of downloading
export AFCKF_BROAD_DIR=$broad     # what the examples after broad.sh take as set
echo "== examples/first-hour/$name.sh in $work"
if ! bash -e -o pipefail "$src/examples/first-hour/$name.sh"; then
  echo "FAIL: examples/first-hour/$name.sh exited non-zero"
  exit 1
fi
for f in "$@"; do
  # A pattern may name several files (traces/*.png): each must exist and hold something.
  matched=0
  for g in $f; do
    [[ -s "$g" ]] || { echo "FAIL: $name.sh did not write $g"; exit 1; }
    matched=1
  done
  [[ $matched -eq 1 ]] || { echo "FAIL: $name.sh wrote nothing matching $f"; exit 1; }
done
echo "== $name.sh: ok"
