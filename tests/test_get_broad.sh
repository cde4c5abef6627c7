#!/usr/bin/env bash
# scripts/get-broad.sh, offline: AFCKF_BROAD_SOURCE is a local copy of BROAD (the shared
# data folder), so the copy, the checksum check and the refusals run without the network.
#   test_get_broad.sh SOURCE_DIR BROAD_DIR
set -uo pipefail
src=$1 broad=$2
script="$src/scripts/get-broad.sh"
if [[ ! -f "$broad/trials.json" ]]; then
  echo "BROAD data absent ($broad)"
  [[ "${AFCKF_REQUIRE_BROAD_DATA:-}" == 1 ]] && exit 1
  exit 77
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

# Usage errors exit 2.
"$script" >/dev/null 2>&1; [[ $? -eq 2 ]] || fail "no DIR: exit 2 expected"
"$script" a b >/dev/null 2>&1; [[ $? -eq 2 ]] || fail "two DIRs: exit 2 expected"

# 1. A fresh copy: every file of broad.sha256 fetched, byte for byte the source's.
AFCKF_BROAD_SOURCE=$broad "$script" "$work/a" > "$work/log" 2>&1 || { cat "$work/log"; fail "fresh copy failed"; }
n=$(grep -cv '^#' "$src/scripts/broad.sha256")
[[ $n -eq 23 ]] || fail "broad.sha256 lists $n files, expected 22 trials and trials.json"
for f in $(awk '!/^#/ { print $2 }' "$src/scripts/broad.sha256"); do
  cmp -s "$broad/$f" "$work/a/$f" || fail "$f differs from the source"
done
grep -q "23 files match scripts/broad.sha256" "$work/log" || fail "summary line missing: $(tail -3 "$work/log")"
[[ -z "$(find "$work/a" -name '.*' -type f)" ]] || fail "a temporary was left in the folder"
# Run again: every file kept, nothing fetched.
AFCKF_BROAD_SOURCE=$broad "$script" "$work/a" > "$work/log" 2>&1 || fail "second run failed"
[[ $(grep -c '^kept' "$work/log") -eq 23 ]] || fail "second run did not keep the 23 files"

# 2. A source whose first trial is corrupted (one byte): refused, nothing written under its name.
mkdir "$work/bad"
cp "$broad/trials.json" "$work/bad/"
cp "$broad/02_undisturbed_slow_rotation_B.hdf5" "$work/bad/"
printf 'X' | dd of="$work/bad/02_undisturbed_slow_rotation_B.hdf5" bs=1 seek=1000 conv=notrunc status=none
AFCKF_BROAD_SOURCE=$work/bad "$script" "$work/b" > "$work/log" 2>&1 && fail "a corrupted file was accepted"
grep -q "02_undisturbed_slow_rotation_B.hdf5 from .* has SHA-256 .*not the published" "$work/log" ||
  fail "no message naming the corrupted file: $(cat "$work/log")"
[[ ! -e "$work/b/02_undisturbed_slow_rotation_B.hdf5" ]] || fail "the corrupted file was written"
[[ -z "$(find "$work/b" -name '.*' -type f)" ]] || fail "a temporary was left after the refusal"

# 3. A file already in DIR with another content: an error, and the file left as it was.
mkdir "$work/c"
echo '{}' > "$work/c/trials.json"
AFCKF_BROAD_SOURCE=$broad "$script" "$work/c" > "$work/log" 2>&1 && fail "a foreign trials.json was accepted"
grep -q "exists with SHA-256" "$work/log" || fail "no message about the existing file"
[[ "$(cat "$work/c/trials.json")" == '{}' ]] || fail "the existing file was replaced"

# 4. A missing source file is named.
mkdir "$work/empty"
AFCKF_BROAD_SOURCE=$work/empty "$script" "$work/d" > "$work/log" 2>&1 && fail "an empty source was accepted"
grep -q "trials.json: no such regular file" "$work/log" || fail "no message naming the missing file"
echo "get-broad: all checks passed"
