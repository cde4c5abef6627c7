#!/usr/bin/env bash
# usage: scripts/slurm/selftest.sh [--afckf PATH] [--shards N] [--timeout SECONDS] [--keep]
#
# Proves scripts/slurm/sweep.sbatch on a real one-node SLURM cluster on this
# machine: runs a small sweep unsharded, then the same sweep as an N-shard
# array plus merge job through sweep.sbatch, and checks that merged/results.csv
# is byte-identical to the unsharded results.csv. Prints PASS or FAIL and the
# wall times; exit code 0 only on PASS.
#
#   --afckf PATH     afckf binary (default: build/experiments/afckf of this
#                    repository; this script builds nothing)
#   --shards N       shards of the SLURM run (default 4)
#   --timeout S      give up waiting for the jobs after S seconds (default 900)
#   --keep           keep the temp folder (configs, logs, results) for a look
#
# Needs root: it installs Debian's slurm-wlm and munge if missing (the one
# system-wide change; on a host whose policy-rc.d allows it, Debian may start
# the packages' own munge service then, which this test neither needs nor
# touches) and runs munged, slurmctld and slurmd as root. Everything else is
# private to a temp folder: its own munge key and socket, a slurm.conf on free
# ports, state and spool folders. Every process it started is stopped and the
# folder removed on exit, also on failure or Ctrl-C.
set -euo pipefail

# The sweep both runs do; adjust freely (without --shard, --threads, --out).
# shellcheck disable=SC2054 # the commas are in values (--filter a,b)
SWEEP_ARGS=(--scenario damaged-rotor
    --grid gyro_scale_error_z=0:0.02:3 --grid mag_motor_field_uT_per_A=0:4:2
    --seeds 1-2 --filter madgwick,afckf --duration 10)
SHARDS=4
TIMEOUT=900
PACKAGES=(slurm-wlm munge)

repo=$(cd "$(dirname -- "${BASH_SOURCE[0]}")/../.." && pwd)
afckf=$repo/build/experiments/afckf
keep=0
tmp=''
pids=() names=() # daemons we started (stopped newest first) and their names
t_install=0 t_install_us=0 t_unsharded='?' t_slurm='?'
verdict_printed=0

# Wall clock in microseconds (EPOCHREALTIME has the locale's decimal mark).
now_us() { echo "${EPOCHREALTIME//[.,]/}"; }
since() { # since START_US: seconds elapsed, one decimal
    local d=$(($(now_us) - $1))
    printf '%d.%d' $((d / 1000000)) $((d % 1000000 / 100000))
}
t_start=$(now_us)

log() { printf '[selftest %6ss] %s\n' "$(since "$t_start")" "$*"; }
die() {
    echo "selftest: error: $*" >&2
    exit 1
}
usage() { sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//p}' "$0"; }

parse_args() {
    while (($#)); do
        case $1 in
            --afckf) afckf=${2:?--afckf needs a path}; shift 2 ;;
            --shards) SHARDS=${2:?--shards needs a number}; shift 2 ;;
            --timeout) TIMEOUT=${2:?--timeout needs seconds}; shift 2 ;;
            --keep) keep=1; shift ;;
            -h | --help) usage; exit 0 ;;
            *) die "unknown option '$1' (see --help)" ;;
        esac
    done
    [[ $SHARDS =~ ^[1-9][0-9]*$ ]] || die "--shards '$SHARDS' is not a positive whole number"
    [[ $TIMEOUT =~ ^[1-9][0-9]*$ ]] || die "--timeout '$TIMEOUT' is not a positive whole number"
}

check_afckf() {
    [[ -x $afckf && -f $afckf ]] ||
        die "no afckf binary at '$afckf': build it first (scripts/build.sh) or pass --afckf PATH"
    afckf=$(realpath -- "$afckf")
    "$afckf" sweep --help >/dev/null 2>&1 ||
        die "'$afckf' has no working 'sweep' command (built before it landed?)"
}

# ---- packages ---------------------------------------------------------------
install_packages() {
    local p missing=() t0 apt_log
    t0=$(now_us)
    for p in "${PACKAGES[@]}"; do
        [[ $(dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null) == installed ]] || missing+=("$p")
    done
    ((${#missing[@]})) || return 0
    log "installing ${missing[*]} (apt-get)"
    apt_log=$(mktemp "${TMPDIR:-/tmp}/afckf-slurm-selftest-apt.XXXXXX")
    if ! { apt-get update -q && DEBIAN_FRONTEND=noninteractive \
        apt-get install -y -q --no-install-recommends "${missing[@]}"; } >"$apt_log" 2>&1; then
        tail -n 20 "$apt_log" >&2
        die "apt-get install ${missing[*]} failed (log: $apt_log)"
    fi
    rm -f -- "$apt_log"
    t_install=$(since "$t0")
    t_install_us=$(($(now_us) - t0))
    log "installed in ${t_install} s; the times below leave the install out"
}

# ---- cleanup ------------------------------------------------------------------
# Processes of this test cluster are found by what they carry in their
# environment: SLURM_CONF pointing into our temp folder, which the daemons, the
# slurmstepd they fork and every job process inherit (sbatch exports the
# submitter's environment), and which no other process can have.
marked_pids() {
    local env_file pid
    for env_file in /proc/[0-9]*/environ; do
        pid=${env_file#/proc/}
        pid=${pid%/environ}
        [[ $pid != "$$" && $pid != "$BASHPID" ]] || continue
        if tr '\0' '\n' 2>/dev/null <"$env_file" | grep -qxF "SLURM_CONF=$tmp/slurm.conf"; then
            echo "$pid"
        fi
    done
}

alive() { # alive PID...: true if any of them still runs
    local pid
    for pid; do kill -0 "$pid" 2>/dev/null && return 0; done
    return 1
}

stop_pids() { # stop_pids PID...: TERM, up to 10 s grace, then KILL
    local i
    (($#)) || return 0
    kill -TERM "$@" 2>/dev/null || true
    for ((i = 0; i < 50; i++)); do
        alive "$@" || return 0
        sleep 0.2
    done
    kill -KILL "$@" 2>/dev/null || true
}

cleanup() {
    local rc=$? i leftover=()
    trap - EXIT INT TERM
    # Clean up as much as possible whatever fails; with our output gone (a
    # reader like tee stopped by the same Ctrl-C) a write fails, not kills us.
    set +e
    trap '' PIPE
    ((verdict_printed)) || echo "FAIL: selftest stopped early (exit code $rc)"
    if [[ -n $tmp && -d $tmp ]]; then
        # Jobs first, while slurmctld and slurmd can still end them cleanly
        # (client commands retry for long against a dead slurmctld: skip then).
        if ((${#pids[@]} >= 2)) && alive "${pids[1]}"; then
            scancel --quiet --user=root 2>/dev/null
            for ((i = 0; i < 20; i++)); do
                [[ -z $(squeue -h -o %i 2>/dev/null) ]] && break
                sleep 0.5
            done
        fi
        # slurmd, slurmctld, munged: newest first.
        for ((i = ${#pids[@]} - 1; i >= 0; i--)); do stop_pids "${pids[i]}"; done
        # From here on our own commands must not carry the marker.
        unset SLURM_CONF
        mapfile -t leftover < <(marked_pids)
        if ((${#leftover[@]})); then
            log "stopping leftover processes of the test cluster: ${leftover[*]}"
            stop_pids "${leftover[@]}"
        fi
        if ((keep)); then
            log "kept $tmp"
        else
            rm -rf -- "$tmp"
        fi
    fi
    exit "$rc"
}

# ---- the cluster --------------------------------------------------------------
free_port() { # free_port AFTER: first port above AFTER that nothing listens on
    local p=$1
    while ((++p < 65536)); do
        (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null || {
            echo "$p"
            return 0
        }
    done
    die "no free TCP port found"
}

# start_daemon NAME CMD...: CMD in the background, in the foreground (-D, -F)
# so that its pid is ours to stop, and in a session of its own so that a Ctrl-C
# at the terminal reaches only this script, whose cleanup then stops the
# jobs before the daemons. stdout and stderr go to log/NAME.log (munged) or
# log/NAME.out (the SLURM daemons, which also write their own .log).
start_daemon() {
    local name=$1 log
    shift
    log=$tmp/log/$name.out
    [[ $name != munged ]] || log=$tmp/log/munged.log
    setsid "$@" >"$log" 2>&1 </dev/null &
    pids+=($!)
    names+=("$name")
}

check_daemons() { # fail at once if one of our daemons has died
    local i
    for i in "${!pids[@]}"; do
        kill -0 "${pids[i]}" 2>/dev/null || {
            log "${names[i]} (pid ${pids[i]}) has died"
            return 1
        }
    done
}

start_munge() {
    local i
    mkdir -p "$tmp/munge"
    chmod 0711 "$tmp/munge" # see the chmod of $tmp
    if command -v mungekey >/dev/null; then
        mungekey --create --keyfile="$tmp/munge/munge.key"
    else # munge before 0.5.14 has no mungekey
        dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
        chmod 0600 "$tmp/munge/munge.key"
    fi
    start_daemon munged munged --foreground --socket="$tmp/munge/munge.socket" \
        --key-file="$tmp/munge/munge.key" --pid-file="$tmp/munge/munged.pid" \
        --seed-file="$tmp/munge/munged.seed"
    for ((i = 0; i < 50; i++)); do
        munge -S "$tmp/munge/munge.socket" -n 2>/dev/null |
            unmunge -S "$tmp/munge/munge.socket" >/dev/null 2>&1 && return 0
        kill -0 "${pids[-1]}" 2>/dev/null || break
        sleep 0.2
    done
    cat "$tmp/log/munged.log" >&2
    die "munged did not come up"
}

write_slurm_conf() {
    local node=$1 ctld_port slurmd_port
    ctld_port=$(free_port $((20000 + RANDOM % 20000)))
    slurmd_port=$(free_port "$ctld_port")
    cat >"$tmp/slurm.conf" <<EOF
# One-node test cluster of scripts/slurm/selftest.sh; everything in $tmp.
ClusterName=afckf-selftest
# The controller is this host under its own name (slurmctld refuses to run
# on a host whose name is not SlurmctldHost), reached over loopback so that
# no name lookup is needed.
SlurmctldHost=$node(127.0.0.1)
NodeName=$node NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=selftest Nodes=ALL Default=YES MaxTime=INFINITE State=UP
# Free ports, not 6817/6818, so a real SLURM on this host is left alone.
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
# Our own munged, not the system one.
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$tmp/munge/munge.socket
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
# No cgroups: track job processes by parent pid, no task binding, no
# accounting, so nothing needs cgroup.conf, a cgroup mount or slurmdbd.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
# Schedule single CPUs, so the shards share the node's cores.
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
# A node that registers is usable at once, even after an earlier DOWN.
ReturnToService=2
# Nothing to mail; this also keeps slurmctld from looking for /bin/mail.
MailProg=/bin/true
EOF
}

start_slurm() {
    local node i state=''
    node=$(uname -n)
    node=${node%%.*}
    mkdir -p "$tmp/state" "$tmp/spool"
    write_slurm_conf "$node"
    export SLURM_CONF=$tmp/slurm.conf # for slurmctld, slurmd and every client command
    start_daemon slurmctld slurmctld -D -f "$SLURM_CONF"
    for ((i = 0; i < 100; i++)); do
        scontrol ping 2>/dev/null | grep -q 'is UP' && break
        check_daemons || { show_logs; die "slurmctld did not come up"; }
        sleep 0.2
    done
    start_daemon slurmd slurmd -D -f "$SLURM_CONF" -N "$node"
    for ((i = 0; i < 150; i++)); do
        state=$(sinfo -h -n "$node" -o %T 2>/dev/null || true)
        [[ $state == idle ]] && {
            log "cluster up: node $node idle ($(sinfo -V))"
            return 0
        }
        check_daemons || { show_logs; die "slurmd did not come up"; }
        sleep 0.2
    done
    show_logs
    die "node $node not idle after 30 s (state '${state}')"
}

show_logs() {
    local f
    for f in "$tmp"/log/* "$tmp"/out*/sharded/logs/*; do
        # a daemon's .out repeats its .log, but has what came before the log opened
        [[ -f $f && ! ($f == *.out && -f ${f%.out}.log) ]] || continue
        echo "---- ${f#"$tmp"/} (last 15 lines)" >&2
        tail -n 15 -- "$f" >&2
    done
}

# ---- the sweeps -----------------------------------------------------------------
job_field() { # job_field JOB FIELD: FIELD=... of scontrol show job (first task)
    scontrol -o show job "$1" 2>/dev/null | head -n 1 | tr ' ' '\n' | sed -n "s/^$2=//p"
}

# Wait until the merge job has ended (it ends also when a shard fails: it is
# submitted with --kill-on-invalid-dep=yes), printing job states as they change.
wait_for_jobs() {
    local array_job=$1 merge_job=$2 deadline=$((SECONDS + TIMEOUT)) states last='' merge_state
    while :; do
        states=$(squeue -h -t all -j "$array_job,$merge_job" -o '%i:%T' 2>/dev/null | sort -V | tr '\n' ' ')
        [[ $states == "$last" ]] || log "jobs: $states"
        last=$states
        merge_state=$(job_field "$merge_job" JobState)
        case $merge_state in
            PENDING | RUNNING | CONFIGURING | COMPLETING | REQUEUED | RESIZING | SUSPENDED | '') ;;
            *) return 0 ;;
        esac
        check_daemons || return 1
        ((SECONDS < deadline)) || {
            log "timeout: jobs not done after $TIMEOUT s"
            return 1
        }
        sleep 2
    done
}

run_test() {
    local outdir="$tmp/out dir" ids array_job merge_job t0 bad
    mkdir -p "$outdir" # a space in the path: sweep.sbatch must quote everything

    log "unsharded sweep: afckf sweep ${SWEEP_ARGS[*]}"
    t0=$(now_us)
    "$afckf" sweep "${SWEEP_ARGS[@]}" --out "$outdir/unsharded" >"$tmp/log/unsharded.log" 2>&1 ||
        { tail -n 20 "$tmp/log/unsharded.log" >&2; die "unsharded sweep failed"; }
    t_unsharded=$(since "$t0")
    log "unsharded sweep done in ${t_unsharded} s"

    t0=$(now_us)
    ids=$("$repo/scripts/slurm/sweep.sbatch" --parsable --shards "$SHARDS" --out "$outdir/sharded" \
        --afckf "$afckf" --sbatch-args "--time=00:20:00" -- "${SWEEP_ARGS[@]}")
    read -r array_job merge_job <<<"$ids"
    log "submitted: shard array job $array_job ($SHARDS tasks), merge job $merge_job"
    wait_for_jobs "$array_job" "$merge_job" || return 1
    t_slurm=$(since "$t0")

    bad=$(squeue -h -t all -j "$array_job" -o '%i:%T' | grep -v ':COMPLETED$' | tr '\n' ' ' || true)
    [[ -z $bad ]] || { log "shard tasks not COMPLETED: $bad"; return 1; }
    [[ $(job_field "$merge_job" JobState) == COMPLETED && $(job_field "$merge_job" ExitCode) == 0:0 ]] || {
        log "merge job $merge_job: $(job_field "$merge_job" JobState), exit code $(job_field "$merge_job" ExitCode)"
        return 1
    }
    log "all $SHARDS shards and the merge COMPLETED in ${t_slurm} s (submit to merged)"
    cmp -- "$outdir/unsharded/results.csv" "$outdir/sharded/merged/results.csv" || {
        log "merged/results.csv differs from the unsharded results.csv"
        return 1
    }
    log "merged/results.csv is byte-identical to the unsharded one ($(wc -l <"$outdir/unsharded/results.csv") lines)"
    report_other_files "$outdir/unsharded" "$outdir/sharded/merged"
}

# For information, not the verdict: the rest of the report (maps, summary...)
# should match too; units/ is the sweep's resume state and .afckf-output the
# marker of a folder afckf owns, neither part of the report.
report_other_files() {
    local differ
    differ=$(diff -rq --exclude=units --exclude=.afckf-output -- "$1" "$2" 2>&1 || true)
    if [[ -z $differ ]]; then
        log "the whole report matches too ($(find "$1" -path "$1/units" -prune -o -type f ! -name .afckf-output -print | wc -l) files)"
    else
        log "note: other report files differ (not part of the verdict):"
        sed "s|$1|unsharded|g; s|^|    |" <<<"$differ" | head -n 20
    fi
}

main() {
    local verdict=FAIL t_cluster t_all
    parse_args "$@"
    trap cleanup EXIT
    trap 'trap "" PIPE; log "interrupted" || true; exit 130' INT
    trap 'trap "" PIPE; log "terminated" || true; exit 143' TERM
    # A closed stdout (selftest.sh | head) would otherwise kill the script by
    # SIGPIPE without a cleanup and leave the daemons running.
    trap 'trap "" PIPE; exit 141' PIPE
    ((EUID == 0)) || die "run as root (installs packages, runs the SLURM daemons as root)"
    check_afckf
    install_packages
    t_start=$(now_us) # the wall times below leave the install out

    tmp=$(mktemp -d "${TMPDIR:-/tmp}/afckf-slurm-selftest.XXXXXX")
    # munged insists that everyone may traverse the folders up to its socket.
    chmod 0711 "$tmp"
    mkdir -p "$tmp/log"

    log "temp folder $tmp, afckf $afckf"
    start_munge
    start_slurm
    t_cluster=$(since "$t_start")
    if run_test; then verdict=PASS; else show_logs; fi
    t_all=$(since "$t_start")
    if ((t_install_us)); then
        t_all+=" s, $(since $((t_start - t_install_us))) s with the apt install (${t_install} s)"
    else
        t_all+=" s (no apt install needed)"
    fi
    verdict_printed=1
    echo "$verdict: sharded SLURM sweep ($SHARDS shards) vs unsharded; cluster start ${t_cluster} s," \
        "unsharded ${t_unsharded} s, SLURM ${t_slurm} s; wall ${t_all}"
    [[ $verdict == PASS ]]
}

main "$@"
