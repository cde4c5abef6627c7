#!/usr/bin/env bash
# The #SBATCH defaults below apply to every job this script becomes; any sbatch
# option given on the command line (or through --sbatch-args) wins over them.
#SBATCH --job-name=afckf-sweep
#SBATCH --cpus-per-task=1
#SBATCH --time=04:00:00
#SBATCH --output=afckf-sweep-%A_%a.out
#
# usage: sweep.sbatch --shards N --out OUT [options] -- SWEEP_ARGS...
#
# A sharded `afckf sweep` on a SLURM cluster. One file, three roles:
#
#  submitter   run directly (not through sbatch): submits an N-task array, one
#              task per shard, and a merge job that starts once every shard
#              has succeeded; prints both job ids and where the results go.
#  shard       as an array task: runs shard $SLURM_ARRAY_TASK_ID/N into
#              OUT/shard-K-of-N with --threads $SLURM_CPUS_PER_TASK (default 1).
#              N is --shards or else $SLURM_ARRAY_TASK_COUNT. By hand:
#                sbatch --array=1-N scripts/slurm/sweep.sbatch --out OUT -- SWEEP_ARGS...
#  merge       with --merge (the submitter adds it): afckf merge of
#              OUT/shard-1-of-N ... OUT/shard-N-of-N into OUT/merged.
#
# SWEEP_ARGS are the `afckf sweep` options without --shard, --threads and
# --out, which this script sets, e.g.
#   --scenario damaged-rotor --grid gyro_scale_error_z=0:0.02:11 --seeds 1-20
#
# options:
#   --shards N          number of shards (array tasks)
#   --out OUT           sweep folder: shards in OUT/shard-K-of-N, logs in
#                       OUT/logs, merged result in OUT/merged
#   --afckf PATH        the afckf binary; default: build/experiments/afckf of
#                       this repository if built, else afckf on PATH. It must be
#                       reachable at the same path on the compute nodes.
#   --cpus T            CPUs per shard task, passed on as --threads (default 1)
#   --throttle M        at most M shards running at once (--array=1-N%M)
#   --sbatch-args STR   extra sbatch options for both jobs, split at blanks,
#                       e.g. "--partition=short --time=1:00:00 --mem=2G"
#   --sbatch-arg ARG    one extra sbatch option, kept whole (may hold spaces)
#   --parsable          print only "ARRAY_JOB_ID MERGE_JOB_ID"
#   --dry-run           print the sbatch commands instead of running them
#   --merge             (merge role; the submitter's merge job uses it)
#   -h, --help          this text
#
# Resuming: a sweep into a folder of the same sweep skips finished work, so a
# failed or cancelled run is finished by submitting the same command again.
# If a shard fails, the merge job is cancelled (--kill-on-invalid-dep=yes).
#
# Without SLURM the shards are independent commands; run them any way you like
# and merge once all have succeeded. With GNU parallel, N=4, two at a time
# (-q keeps arguments that hold spaces whole):
#   parallel -j 2 -q afckf sweep SWEEP_ARGS... --shard {}/4 --threads 1 \
#       --out OUT/shard-{}-of-4 ::: $(seq 1 4)
#   afckf merge OUT/shard-{1..4}-of-4 --out OUT/merged
# Other batch systems: an array job whose task K (1-based; PBS $PBS_ARRAY_INDEX,
# LSF $LSB_JOBINDEX, SGE $SGE_TASK_ID) runs the same `afckf sweep` with
# --shard K/N --out OUT/shard-K-of-N, and a job depending on it for the merge.
#
# Exit code 0 on success, 1 on any error (message on stderr).

set -euo pipefail

die() {
    echo "sweep.sbatch: error: $*" >&2
    exit 1
}

usage() {
    # The comment block above is the help text; in a batch job $0 is SLURM's
    # copy of this file, which holds the same text.
    sed -n '/^# usage:/,/^# Exit code/s/^# \{0,1\}//p' "$0"
}

is_count() { [[ $1 =~ ^[1-9][0-9]*$ ]]; }

# ---- options -------------------------------------------------------------
shards='' out='' afckf='' cpus=1 throttle='' parsable=0 dry_run=0 merge_role=0
sbatch_extra=() sweep_args=()

parse_args() {
    local words
    while (($#)); do
        case $1 in
            --shards | --out | --afckf | --cpus | --throttle | --sbatch-args | --sbatch-arg)
                (($# >= 2)) || die "$1 needs a value"
                case $1 in
                    --shards) shards=$2 ;;
                    --out) out=$2 ;;
                    --afckf) afckf=$2 ;;
                    --cpus) cpus=$2 ;;
                    --throttle) throttle=$2 ;;
                    --sbatch-args)
                        read -ra words <<<"$2"
                        sbatch_extra+=("${words[@]}")
                        ;;
                    --sbatch-arg) sbatch_extra+=("$2") ;;
                esac
                shift 2
                ;;
            --parsable) parsable=1; shift ;;
            --dry-run) dry_run=1; shift ;;
            --merge) merge_role=1; shift ;;
            -h | --help) usage; exit 0 ;;
            --) shift; sweep_args=("$@"); return ;;
            *) die "unknown option '$1' (sweep options go after --; see --help)" ;;
        esac
    done
}

# The sweep options this script owns must not come twice: afckf would take one
# of the two and the shard folders would not be what merge expects.
check_sweep_args() {
    local a
    ((${#sweep_args[@]})) || die "no sweep options after -- (see --help)"
    for a in "${sweep_args[@]}"; do
        case $a in
            --shard | --shard=* | --out | --out=* | --threads | --threads=*)
                die "'$a' after --: this script sets --shard, --out and --threads (use --cpus for threads)" ;;
        esac
    done
}

# The afckf to run: --afckf, else this checkout's build, else PATH. Only the
# submitter sees the checkout ($0 is a spool copy in a job), so it hands the
# absolute path on to the jobs.
resolve_afckf() {
    local here candidate
    if [[ -n $afckf ]]; then
        candidate=$afckf
        [[ $candidate == */* ]] || candidate=$(command -v -- "$candidate") ||
            die "--afckf '$afckf': not found on PATH"
    else
        here=$(cd "$(dirname -- "${BASH_SOURCE[0]}")" && pwd)
        if [[ -x $here/../../build/experiments/afckf ]]; then
            candidate=$here/../../build/experiments/afckf
        elif [[ -n ${SLURM_SUBMIT_DIR-} && -x $SLURM_SUBMIT_DIR/build/experiments/afckf ]]; then
            candidate=$SLURM_SUBMIT_DIR/build/experiments/afckf
        elif ! candidate=$(command -v afckf); then
            die "no afckf found: not built in this checkout (scripts/build.sh) nor on PATH; pass --afckf PATH"
        fi
    fi
    [[ -f $candidate && -x $candidate ]] || die "afckf '$candidate' is not an executable file"
    afckf=$(realpath -- "$candidate")
}

shard_dir() { printf '%s/shard-%s-of-%s' "$out" "$1" "$2"; }

# ---- role: one shard, as a SLURM array task --------------------------------
run_shard() {
    local k=$SLURM_ARRAY_TASK_ID threads=${SLURM_CPUS_PER_TASK:-1} start rc
    [[ -n $out ]] || die "--out is required"
    check_sweep_args
    if [[ -z $shards ]]; then
        # SLURM_ARRAY_TASK_COUNT is N only for --array=1-N (a resubmitted
        # --array=2,5 has 2 tasks of a larger sweep): refuse to guess then.
        shards=${SLURM_ARRAY_TASK_COUNT:-}
        [[ -n $shards ]] || die "SLURM_ARRAY_TASK_COUNT is not set: pass --shards N"
        [[ ${SLURM_ARRAY_TASK_MIN-1} == 1 && ${SLURM_ARRAY_TASK_MAX-$shards} == "$shards" ]] ||
            die "the array is not 1-N (min ${SLURM_ARRAY_TASK_MIN-?}, max ${SLURM_ARRAY_TASK_MAX-?}, ${shards} tasks): pass --shards N"
    fi
    is_count "$shards" || die "--shards '$shards' is not a positive whole number"
    if ! [[ $k =~ ^[0-9]+$ ]] || ((k < 1 || k > shards)); then
        die "array task id $k is outside 1..$shards (submit with --array=1-$shards)"
    fi
    is_count "$threads" || threads=1
    resolve_afckf
    mkdir -p -- "$out"
    echo "afckf sweep shard $k/$shards on $(hostname), $threads thread(s), job ${SLURM_ARRAY_JOB_ID-?}_$k, $(date -Is)"
    echo "afckf: $afckf"
    start=$SECONDS
    rc=0
    "$afckf" sweep "${sweep_args[@]}" --shard "$k/$shards" --threads "$threads" \
        --out "$(shard_dir "$k" "$shards")" || rc=$?
    echo "shard $k/$shards: exit code $rc after $((SECONDS - start)) s, $(date -Is)"
    return "$rc"
}

# ---- role: merge, as the job that runs after the array ---------------------
run_merge() {
    local k dir dirs=() missing=()
    [[ -n $out ]] || die "--out is required"
    is_count "${shards:-x}" || die "--merge needs --shards N"
    resolve_afckf
    for ((k = 1; k <= shards; k++)); do
        dir=$(shard_dir "$k" "$shards")
        if [[ -d $dir ]]; then dirs+=("$dir"); else missing+=("$k"); fi
    done
    ((${#missing[@]} == 0)) || die "shard folder(s) missing in '$out': ${missing[*]} of $shards"
    echo "afckf merge of $shards shards on $(hostname), job ${SLURM_JOB_ID-?}, $(date -Is)"
    "$afckf" merge "${dirs[@]}" --out "$out/merged"
    echo "merged: $out/merged/results.csv"
}

# ---- role: submitter ---------------------------------------------------------
print_cmd() { printf '%q ' "$@"; echo; }

submit() {
    local script array_job merge_job array_spec reply common
    is_count "${shards:-x}" || die "--shards N is required, a positive whole number (got '${shards}')"
    [[ -n $out ]] || die "--out OUT is required"
    is_count "$cpus" || die "--cpus '$cpus' is not a positive whole number"
    [[ -z $throttle ]] || is_count "$throttle" || die "--throttle '$throttle' is not a positive whole number"
    # sbatch reads % in --output as a file name pattern.
    [[ $out != *%* ]] || die "--out '$out' holds a '%', which sbatch would read as a pattern"
    check_sweep_args
    resolve_afckf
    # Catch an afckf built before `sweep` existed now, not in N failed tasks.
    "$afckf" sweep --help >/dev/null 2>&1 ||
        die "'$afckf sweep --help' failed: this afckf has no sweep command (rebuild it?)"
    ((dry_run)) || command -v sbatch >/dev/null ||
        die "sbatch not found: not a SLURM submit host? (--help shows GNU parallel and other batch systems)"

    script=$(realpath -- "${BASH_SOURCE[0]}")
    out=$(realpath -m -- "$out")
    ((dry_run)) || mkdir -p -- "$out/logs" # sbatch does not create log folders
    array_spec=1-$shards${throttle:+%$throttle}
    common=(--out "$out" --afckf "$afckf")

    local array_cmd=(sbatch --parsable --array="$array_spec" --job-name=afckf-sweep
        --cpus-per-task="$cpus" --output="$out/logs/shard-%a-of-$shards.%A.out"
        "${sbatch_extra[@]}" "$script" --shards "$shards" "${common[@]}" -- "${sweep_args[@]}")
    local merge_cmd=(sbatch --parsable --kill-on-invalid-dep=yes --job-name=afckf-merge
        --cpus-per-task=1 --time=00:30:00 --output="$out/logs/merge.%j.out"
        "${sbatch_extra[@]}" "$script" --merge --shards "$shards" "${common[@]}")

    if ((dry_run)); then
        print_cmd "${array_cmd[@]}"
        print_cmd "${merge_cmd[0]}" --dependency=afterok:ARRAY_JOB_ID "${merge_cmd[@]:1}"
        return 0
    fi
    reply=$("${array_cmd[@]}") || die "sbatch of the shard array failed"
    array_job=${reply%%;*} # --parsable prints "id" or "id;cluster"
    if ! reply=$("${merge_cmd[0]}" --dependency="afterok:$array_job" "${merge_cmd[@]:1}"); then
        scancel "$array_job" || true
        die "sbatch of the merge job failed; cancelled the shard array $array_job"
    fi
    merge_job=${reply%%;*}

    if ((parsable)); then
        echo "$array_job $merge_job"
        return 0
    fi
    cat <<EOF
submitted afckf sweep in $shards shards
  shard array: job $array_job ($shards tasks, $cpus CPU(s) each)
  merge:       job $merge_job (starts when every shard has succeeded)
  shards:      $out/shard-K-of-$shards
  logs:        $out/logs
  results:     $out/merged/results.csv
  watch:       squeue -j $array_job,$merge_job
EOF
}

main() {
    parse_args "$@"
    if ((merge_role)); then
        run_merge
    elif [[ -n ${SLURM_ARRAY_TASK_ID-} ]]; then
        run_shard
    elif [[ ${ENVIRONMENT-} == BATCH ]]; then
        # sbatch without --array: the submitter inside a job would be a
        # surprise (and needs the checkout, which a batch job does not see).
        die "submitted without --array: run this script directly to submit, or use sbatch --array=1-N (see --help)"
    else
        submit
    fi
}

main "$@"
