#!/usr/bin/env bash
# Downloads the BROAD trials (Laidig et al., "BROAD - A Benchmark for Robust Inertial
# Orientation Estimation", Data 6(7), 2021; CC BY 4.0) from the dataset's public repository
# into DIR and checks every file against scripts/broad.sha256.
#
#   scripts/get-broad.sh DIR          the 22 trials and trials.json that docs/ measures on
#   scripts/get-broad.sh --all DIR    every trial trials.json lists (39); those without a
#                                     recorded checksum are named as unchecked
#
# Then `export AFCKF_BROAD_DIR=DIR`: afckf broad, the --data/--train/--test specs and the
# tests find BROAD there.
#
# AFCKF_BROAD_SOURCE replaces the download: a URL prefix (the default is
# https://github.com/dlaidig/broad/raw/HEAD/data_hdf5) or a local folder holding the files
# (offline; what the tests use). A file already in DIR with the right checksum is kept; one
# with another checksum is an error and left as it is. Each file is fetched to a temporary
# beside it and moved into place only once its checksum holds, so DIR never holds a partial
# or wrong file under a trial's name.
set -euo pipefail

usage() { sed -n '2,19p' "$0" | sed 's/^# \{0,1\}//'; }
all=0
case "${1:-}" in
  -h|--help) usage; exit 0 ;;
  --all) all=1; shift ;;
esac
if [[ $# -ne 1 || -z "$1" || "$1" == -* ]]; then
  echo "usage: scripts/get-broad.sh [--all] DIR (see --help)" >&2
  exit 2
fi
dir=$1
here=$(cd "$(dirname "$0")" && pwd)
sums="$here/broad.sha256"
source=${AFCKF_BROAD_SOURCE:-https://github.com/dlaidig/broad/raw/HEAD/data_hdf5}

if [[ -e "$dir" && ! -d "$dir" ]]; then echo "get-broad: $dir exists and is not a folder" >&2; exit 1; fi
if [[ -L "$dir" ]]; then echo "get-broad: $dir is a symbolic link; give the folder itself" >&2; exit 1; fi
mkdir -p "$dir"

tmp=""
cleanup() { [[ -n "$tmp" && -e "$tmp" ]] && rm -f "$tmp"; return 0; }
trap cleanup EXIT
trap 'cleanup; exit 130' INT TERM HUP

# fetch NAME TARGET: copies or downloads one file of the source to TARGET.
fetch() {
  local name=$1 target=$2
  if [[ "$source" == *://* ]]; then
    curl --fail --location --silent --show-error --retry 3 --output "$target" "$source/$name"
  else
    if [[ ! -f "$source/$name" || -L "$source/$name" ]]; then
      echo "get-broad: $source/$name: no such regular file (AFCKF_BROAD_SOURCE=$source)" >&2
      return 1
    fi
    cp -- "$source/$name" "$target"
  fi
}

# expected NAME: the recorded SHA-256 of NAME, or nothing.
expected() { awk -v n="$1" '!/^#/ && $2 == n { print $1 }' "$sums"; }

# get NAME: NAME into DIR, checked; prints one line saying what happened.
checked=0 unchecked=()
get() {
  local name=$1 want have
  want=$(expected "$name")
  if [[ -e "$dir/$name" ]]; then
    if [[ -L "$dir/$name" || ! -f "$dir/$name" ]]; then
      echo "get-broad: $dir/$name exists and is not a regular file: left as it is" >&2; return 1
    fi
    have=$(sha256sum -- "$dir/$name" | cut -d' ' -f1)
    if [[ -n "$want" && "$have" != "$want" ]]; then
      echo "get-broad: $dir/$name exists with SHA-256 $have, not the published $want: left as it is" >&2
      return 1
    fi
    echo "kept       $name"
    [[ -n "$want" ]] && checked=$((checked + 1)) || unchecked+=("$name")
    return 0
  fi
  tmp=$(mktemp "$dir/.$name.XXXXXX")
  fetch "$name" "$tmp"
  have=$(sha256sum -- "$tmp" | cut -d' ' -f1)
  if [[ -n "$want" && "$have" != "$want" ]]; then
    echo "get-broad: $name from $source has SHA-256 $have, not the published $want: not written" >&2
    return 1
  fi
  chmod 0644 "$tmp"
  mv -- "$tmp" "$dir/$name"
  tmp=""
  echo "fetched    $name"
  [[ -n "$want" ]] && checked=$((checked + 1)) || unchecked+=("$name")
}

get trials.json
if [[ $all -eq 1 ]]; then
  # Every trial trials.json names (it lists the whole dataset), as NAME.hdf5.
  mapfile -t names < <(python3 -c 'import json, sys; print("\n".join(t + ".hdf5" for t in json.load(open(sys.argv[1]))["trials"]))' "$dir/trials.json")
else
  mapfile -t names < <(awk '!/^#/ && $2 ~ /\.hdf5$/ { print $2 }' "$sums")
fi
for name in "${names[@]}"; do
  case "$name" in */*|.*|"") echo "get-broad: trials.json names '$name', which is no file name" >&2; exit 1 ;; esac
  get "$name"
done
echo "get-broad: ${#names[@]} trials and trials.json in $dir; $checked files match scripts/broad.sha256"
if [[ ${#unchecked[@]} -gt 0 ]]; then
  echo "get-broad: no recorded checksum, not checked: ${unchecked[*]}"
fi
echo "get-broad: now: export AFCKF_BROAD_DIR=$dir"
