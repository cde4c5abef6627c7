#!/usr/bin/env bash
# Fuzzing with libFuzzer: configures a clang-14 build in build-fuzz (AFCKF_BUILD_FUZZERS: the
# whole project with AddressSanitizer, UndefinedBehaviorSanitizer and coverage), builds the
# targets of tests/fuzz, makes their seed corpora from real files in a scratch folder, runs
# every target for SECONDS (default 60) two at a time, and prints per target its executions,
# exec/s, coverage, corpus and findings. Exits 1 when any target found a crash, a sanitizer
# report, a timeout, a leak or an out-of-memory input.
#
#   scripts/fuzz.sh [SECONDS]
#   AFCKF_FUZZ_TARGETS="csv_trial broad_hdf5" scripts/fuzz.sh 600    # some targets only
#
# Targets: csv_trial (parse_csv_trial), broad_hdf5 (read_broad_hdf5_image), hdf5_links
# (read_broad_hdf5_image on files built from the input with links, external storage, virtual
# datasets, filters: it must read nothing but the image; a canary FIFO catches any other
# file opened, as a timeout), params_ini
# (ParamSet::apply_ini of every filter), calibration_ini (parse_calibration_ini), trial_spec
# (parse_sim_spec), trials_json (BROAD's trials.json), sweep_folder (a shard's sweep.json and
# results.csv, what afckf merge reads), script_names (the gnuplot script generators of
# plot.cpp, with arbitrary trial, file and series names and titles). A documented refusal
# (afckf::Error, std::runtime_error, std::invalid_argument) is a normal outcome; see
# tests/fuzz/*.cpp.
#
# Needs clang-14 and libFuzzer: `scripts/setup.sh --fuzz` installs them (not part of the
# default set, CI does not fuzz). The seeds come from `afckf simulate`, `afckf filters --ini`,
# presets/ and, when present, the BROAD trials in ../shared/data/broad (or
# $AFCKF_SHARED_DIR/data/broad), cut to a few rows by afckf_fuzz_broad_seed. Everything a run
# makes stays in build-fuzz/fuzz-run/TARGET/: seeds/, corpus/ (kept and grown across runs;
# AFCKF_FUZZ_FRESH=1 starts it again from the seeds), findings/ (crash-*, leak-*, oom-*,
# timeout-* inputs) and log.txt. Reproduce a finding with
#   build-fuzz/tests/fuzz/fuzz_TARGET build-fuzz/fuzz-run/TARGET/findings/crash-...
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-60}
[[ $seconds =~ ^[1-9][0-9]*$ ]] || { echo "usage: scripts/fuzz.sh [SECONDS]" >&2; exit 2; }
build=${AFCKF_FUZZ_BUILD_DIR:-$here/build-fuzz}
jobs=${AFCKF_JOBS:-2}
all_targets=(csv_trial broad_hdf5 hdf5_links params_ini calibration_ini trial_spec trials_json sweep_folder script_names)
read -r -a targets <<<"${AFCKF_FUZZ_TARGETS:-${all_targets[*]}}"

"$here/scripts/setup.sh" --fuzz

# ---- build -------------------------------------------------------------------------------
launcher=()
command -v ccache >/dev/null 2>&1 && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
# -O1 -g: sanitizer reports with usable stacks at a fraction of -O0's cost. The tests are
# not built: the fuzz targets and the afckf command (for seeds) are all this needs.
cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" -DCMAKE_C_FLAGS_DEBUG="-O1 -g" \
  -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 -DAFCKF_BUILD_FUZZERS=ON -DAFCKF_BUILD_TESTS=OFF -DAFCKF_BUILD_PYTHON=OFF \
  "${launcher[@]}" >/dev/null
cmake --build "$build" -j "$jobs" --target afckf afckf_fuzz_broad_seed afckf_fuzz_broad_regressions "${targets[@]/#/fuzz_}"

# ---- seed corpora --------------------------------------------------------------------------
run_dir=$build/fuzz-run
afckf=$build/experiments/afckf
export ASAN_OPTIONS=detect_leaks=0  # the helpers below are not under test
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT

seed_dir() {  # seed_dir TARGET: an empty seeds/ folder for TARGET
  rm -rf "$run_dir/$1/seeds"
  mkdir -p "$run_dir/$1/seeds" "$run_dir/$1/findings"
  echo "$run_dir/$1/seeds"
}
shared=${AFCKF_SHARED_DIR:-$(dirname "$here")/shared}
broad_dir=$shared/data/broad

make_seeds() {
  local t=$1 dir
  dir=$(seed_dir "$t")
  case $t in
    csv_trial)
      # Simulated flights, short: a MARG file with truth, its header keys and both scenarios.
      "$afckf" simulate --scenario healthy --seed 1 --duration 0.05 --out "$dir/healthy.csv" >/dev/null
      "$afckf" simulate --scenario damaged-rotor --seed 2 --duration 0.03 --set failure_time_s=0.01 --out "$dir/damaged.csv" >/dev/null
      mv "$dir"/*.truth.ini "$scratch/" 2>/dev/null || true
      # 6D, columns reordered, an eval column, CRLF line ends.
      printf 't,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z,eval\r\n0,0,0,9.81,0,0,0,1\r\n0.01,0,0.1,9.8,0.01,0,0,0\r\n' \
        >"$dir/six_d.csv"
      printf '# imu_rate_hz = 100\n# mag_unit = uT\nt,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z,mag_fresh\n0,0,0,0,0,0,9.81,20,0,-40,1\n0.01,0,0,0,0,0,9.81,20,0,-40,0\n' \
        >"$dir/marg.csv"
      ;;
    broad_hdf5)
      local n=0 f stem layout
      for stem in 02_undisturbed_slow_rotation_B 05_undisturbed_slow_rotation_with_breaks_B 24_disturbed_tapping_A; do
        f=$broad_dir/$stem.hdf5
        [[ -f $f ]] || continue
        for layout in contiguous chunked latest; do
          "$build/tests/fuzz/afckf_fuzz_broad_seed" "$f" "$dir/${stem:0:2}_$layout.hdf5" 6 "$layout"
          n=$((n + 1))
        done
      done
      # The synthetic trial and its hostile variants that ctest replays (make_broad_regressions.cpp).
      "$build/tests/fuzz/afckf_fuzz_broad_regressions" "$dir" >/dev/null
      if [[ $n -eq 0 ]]; then
        echo "fuzz: no BROAD trials in $broad_dir: broad_hdf5 starts from the synthetic seeds only" >&2
      fi
      ;;
    hdf5_links)
      # Programs (tests/fuzz/fuzz_hdf5_links.cpp): a flags byte, then per dataset form,
      # parameter, tweak, position. A valid trial; chunked with deflate and shuffle; and one
      # of each feature that reaches beyond the file, on imu_gyr.
      printf '\x00' >"$dir/valid"
      printf '\x02\x01\x1f\x00\x00\x01\x38\x00\x00\x02\x00\x00\x00\x01\x07\x00\x00\x01\x03\x00\x00' >"$dir/chunked"
      local form
      for form in 3 4 5 6 7 10; do printf "\\x02\\x0$(printf %x $form)" >"$dir/form_$form"; done
      printf '\xe3\x01\x40' >"$dir/gone_filter"
      printf '\x02\x06\x01' >"$dir/soft_hidden"
      printf '\x02\x04\x04' >"$dir/virtual_unlimited"
      ;;
    params_ini)
      local name
      for name in $("$afckf" filters --names); do "$afckf" filters --ini "$name" >"$dir/$name.ini"; done
      cp "$here"/presets/*.ini "$dir/"
      printf '[afckf]\n; a comment\nbeta = 2\nuse_magnetometer = true\n' >"$dir/section.ini"
      ;;
    calibration_ini)
      "$afckf" simulate --scenario healthy --seed 3 --duration 0.05 --out "$scratch/cal.csv" >/dev/null
      "$afckf" simulate --scenario damaged-rotor --seed 4 --duration 0.05 --set failure_time_s=0.02 --out "$scratch/cal_d.csv" >/dev/null
      cp "$scratch/cal.truth.ini" "$dir/healthy.truth.ini"
      cp "$scratch/cal_d.truth.ini" "$dir/damaged.truth.ini"
      printf '[gyro]\ngyro_offset_x_rad_s = 0.01\ngyro_offset_y_rad_s = -0.02\ngyro_offset_z_rad_s = 0\n; sigma\ngyro_offset_x_rad_s_std = 1e-4\ngyro_residual_rms = 0.5\ngyro_samples = 1000\n' \
        >"$dir/gyro.ini"
      ;;
    trial_spec)
      printf 'sim:damaged-rotor:1-5:10' >"$dir/range"
      printf 'sim:healthy:3' >"$dir/one"
      printf 'sim:healthy:1,2,7-9:0.5' >"$dir/list"
      printf 'sim:healthy:9007199254740992:1e-3' >"$dir/largest"
      ;;
    sweep_folder)  # a finished shard's manifest and table, of a grid and of a Latin hypercube
      "$afckf" sweep --values rho=0.05,0.1 --grid gyro_scale_error_z=0:0.01:2 --seeds 1-2 --duration 0.05 --set failure_time_s=0.01 \
        --filter gyro,accmag --shard 1/2 --threads 1 --out "$scratch/sweep_grid" >/dev/null 2>&1
      "$afckf" sweep --lhs 3 --grid rho=0:0.1 --values mag_rate_hz=50,100 --seeds 1 --duration 0.05 --set failure_time_s=0.01 \
        --filter gyro --shard 1/1 --threads 1 --out "$scratch/sweep_lhs" >/dev/null 2>&1
      for s in grid lhs; do
        { cat "$scratch/sweep_$s/sweep.json"; printf '@@\n'; cat "$scratch/sweep_$s/results.csv"; } >"$dir/$s"
      done
      ;;
    script_names)  # texts separated by NUL: names meant to break out of a comment or a string
      printf 'trial\0gyro.trace\0errors\0t (s)\0error (deg)\0err_total_deg\0kappa\0note' >"$dir/plain"
      printf 't\nsystem("id > INJECTED")\nt\0a\rb\0`id`\0"`id`"\0x\047\nsystem(1)\0$(id)\0@m #;\0c\\' >"$dir/hostile"
      printf '\001\033[31m\177\0\0\0\0\0\0\0' >"$dir/control"
      ;;
    trials_json)
      [[ -f $broad_dir/trials.json ]] && cp "$broad_dir/trials.json" "$dir/"
      printf '{"groups": [{"name": "all_trials"}, {"name": "disturbed"}], "trials": {"24_disturbed_tapping_A": {"groups": ["all_trials", "disturbed"]}, "02_undisturbed_slow_rotation_B": {"groups": ["all_trials"]}}}\n' \
        >"$dir/small.json"
      ;;
  esac
  local dict=$here/tests/fuzz/$t.dict
  if [[ $t == params_ini ]]; then  # every parameter name and choice label, from the seeds
    dict=$run_dir/$t/$t.dict
    grep -ho '^[a-z0-9_]* =' "$dir"/*.ini | sed 's/ =$//' | sort -u | sed 's/.*/"&"/' >"$dict"
  fi
  [[ -f $dict ]] && echo "$dict" >"$run_dir/$t/dict_path" || rm -f "$run_dir/$t/dict_path"
}

for t in "${targets[@]}"; do
  make_seeds "$t"
  corpus=$run_dir/$t/corpus
  [[ ${AFCKF_FUZZ_FRESH:-0} == 1 ]] && rm -rf "$corpus"
  mkdir -p "$corpus"
  cp "$run_dir/$t/seeds"/* "$corpus/" 2>/dev/null || true
done
unset ASAN_OPTIONS

# ---- fuzz ---------------------------------------------------------------------------------
# Any sanitizer report ends the input as a crash; leaks count (LeakSanitizer). -fork=1 with
# -ignore_*: a finding is saved and fuzzing goes on for the whole time, so one shallow crash
# (say inside libhdf5) does not hide the rest; every finding lands in findings/.
asan_options=detect_leaks=1:halt_on_error=1:symbolize=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
run_target() {
  local t=$1 dir=$run_dir/$1 dict=() asan=$asan_options lsan=
  [[ -f $dir/dict_path ]] && dict=(-dict="$(cat "$dir/dict_path")")
  if [[ $t == broad_hdf5 || $t == hdf5_links ]]; then
    # libhdf5 itself, on a corrupt image (hdf5_links: on a refused one): it asks malloc for impossible sizes (terabytes, read
    # from the image) and copes when malloc says no, as glibc's does, so ASan is told to say
    # no too instead of aborting; and its leaks on a failed open are suppressed (the .supp
    # file says which). Crashes, overflows and allocations over -malloc_limit_mb still count.
    asan+=:allocator_may_return_null=1
    lsan=suppressions=$here/tests/fuzz/hdf5.lsan.supp:print_suppressions=0
  fi
  # hdf5_links makes its canary FIFO and scratch file in $TMPDIR: one of its own, emptied
  # after the run (children stopped at the time limit leave theirs).
  rm -rf "$dir/tmp" && mkdir -p "$dir/tmp"
  TMPDIR=$dir/tmp ASAN_OPTIONS=$asan LSAN_OPTIONS=$lsan "$build/tests/fuzz/fuzz_$t" "$dir/corpus" -max_total_time="$seconds" -timeout=5 -rss_limit_mb=2048 \
    -malloc_limit_mb=1024 -max_len=65536 -fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 \
    -print_funcs=0 -artifact_prefix="$dir/findings/" "${dict[@]}" >"$dir/log.txt" 2>&1 || true
  rm -rf "$dir/tmp"
}
echo "fuzz: ${#targets[@]} targets, ${seconds} s each, two at a time"
pids=()
for t in "${targets[@]}"; do
  find "$run_dir/$t/findings" -type f -delete
  run_target "$t" &
  pids+=($!)
  if [[ ${#pids[@]} -ge 2 ]]; then
    wait "${pids[0]}"
    pids=("${pids[@]:1}")
  fi
done
wait

# ---- report -------------------------------------------------------------------------------
status=0
printf '%-16s %7s %12s %8s %6s %7s %8s  %s\n' target seconds executions exec/s cov features corpus findings
for t in "${targets[@]}"; do
  dir=$run_dir/$t
  # Fork mode's status lines: "#EXECS: cov: C ft: F corp: N exec/s R oom/timeout/crash: a/b/c time: Ts ..."
  last=$(grep -E '^#[0-9]+: cov:' "$dir/log.txt" | tail -1 || true)
  execs=$(sed -E 's/^#([0-9]+):.*/\1/' <<<"$last")
  cov=$(sed -nE 's/.* cov: ([0-9]+).*/\1/p' <<<"$last")
  ft=$(sed -nE 's/.* ft: ([0-9]+).*/\1/p' <<<"$last")
  took=$(sed -nE 's/.* time: ([0-9]+)s.*/\1/p' <<<"$last")
  rate=  # the average over the run (the status line's own exec/s is the last job's)
  [[ -n $execs && -n $took && $took -gt 0 ]] && rate=$((execs / took))
  corpus=$(find "$dir/corpus" -type f | wc -l)
  findings=$(find "$dir/findings" -type f | wc -l)
  kinds=$(find "$dir/findings" -type f -printf '%f\n' | sed -E 's/-.*//' | sort | uniq -c | awk '{printf "%s%s %s", (NR>1?", ":""), $1, $2}')
  printf '%-16s %7s %12s %8s %6s %7s %8s  %s\n' "$t" "${took:-?}" "${execs:-?}" "${rate:-?}" "${cov:-?}" "${ft:-?}" \
    "$corpus" "${findings}${kinds:+ ($kinds)}"
  [[ -z $last ]] && { echo "fuzz: $t printed no status (see $dir/log.txt)" >&2; status=1; }
  [[ $findings -gt 0 ]] && status=1
done
[[ $status -eq 0 ]] && echo "fuzz: no findings" || echo "fuzz: findings or errors above; inputs in $run_dir/TARGET/findings/"
exit $status
