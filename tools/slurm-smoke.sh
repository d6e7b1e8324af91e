#!/usr/bin/env bash
# Slurm smoke test: stands up a one-node Slurm cluster on localhost, submits a sweep through
# examples/slurm/submit.sh (a 4-task job array and its dependent merge) and checks that the
# merged runs.csv and points.csv are byte for byte those of the same sweep run unsharded.
# Then, all at once: the array resubmitted into the finished directory (every run skipped, the
# runs' files unchanged); the sweep in 10 tasks for its 8 runs (two tasks with no runs, same
# bytes); another sweep into the finished directory (refused by submit.sh before queueing, and
# by every task of an array queued by hand; nothing changed); a stepped array (0-6:2), whose 4 tasks are the 4 shards; and a
# list (1,3), which the binary refuses (its task ids do not say which shard they are).
#
#   sudo tools/slurm-smoke.sh            # as root: CI runs it from .ci/run
#
# Installs slurm-wlm and munge with apt-get if missing. Starts munged (unless one answers
# already), slurmctld -D and slurmd -D; the cluster's config, state, spool and logs live in a
# fresh temp dir (SLURM_CONF points at it: /etc/slurm is not touched). Every daemon it starts
# is stopped by pid on exit. A daemon that does not come up fails the test with its log.
# Environment: SALTATION (binary; default: cargo build --release, then target/release/saltation),
# SLURM_SMOKE_TIMEOUT (seconds to wait for the jobs, default 180), SLURM_SMOKE_KEEP=1 (keep
# the temp dir).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
export PATH="$PATH:/usr/sbin:/sbin"
start=$SECONDS
timeout_s=${SLURM_SMOKE_TIMEOUT:-180}

say() { echo "slurm-smoke: [$((SECONDS - start)) s] $*" >&2; }
fail() {
    echo "slurm-smoke: FAIL: $*" >&2
    exit 1
}
tail_of() { # FILE...: the last lines of each, for a failure's reason
    local f
    for f in "$@"; do
        if [ -s "$f" ]; then
            echo "---- tail of $f" >&2
            tail -n 25 "$f" >&2
        fi
    done
}

[ "$(id -u)" = 0 ] || fail "run as root (it installs packages and starts munged, slurmctld and slurmd)"

# --- packages ---------------------------------------------------------------------------
missing=()
for c in munged munge unmunge slurmctld slurmd sbatch scontrol sinfo; do
    command -v "$c" >/dev/null || missing+=("$c")
done
if [ ${#missing[@]} -gt 0 ]; then
    say "installing slurm-wlm and munge with apt-get (missing: ${missing[*]})"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null || fail "apt-get update failed"
    apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null ||
        fail "apt-get install slurm-wlm munge failed"
    for c in "${missing[@]}"; do
        command -v "$c" >/dev/null || fail "$c still missing after installing slurm-wlm and munge"
    done
fi

# --- the binary -------------------------------------------------------------------------
if [ -n "${SALTATION:-}" ]; then
    bin=$(command -v "$SALTATION") || fail "SALTATION=$SALTATION: not found"
else
    say "cargo build --release"
    (cd "$root" && cargo build --release --locked --quiet --bin saltation) || fail "cargo build failed"
    bin=$root/target/release/saltation
fi
[ -x "$bin" ] || fail "$bin: not an executable"
export SALTATION=$bin

# --- cleanup: what this script started, by pid ----------------------------------------------
tmp=$(mktemp -d /tmp/slurm-smoke.XXXXXX)
ctld_pid=""
slurmd_pid=""
munged_pid=""
jobs_submitted=()
cleanup() {
    local rc=$? pid
    trap - EXIT INT TERM
    if [ ${#jobs_submitted[@]} -gt 0 ] && [ -n "$ctld_pid" ] && kill -0 "$ctld_pid" 2>/dev/null; then
        scancel "${jobs_submitted[@]}" 2>/dev/null || true
    fi
    for pid in $slurmd_pid $ctld_pid; do
        kill "$pid" 2>/dev/null || continue
        for _ in $(seq 50); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.1
        done
        kill -9 "$pid" 2>/dev/null || true
        wait "$pid" 2>/dev/null || true
    done
    if [ -n "$munged_pid" ] && kill "$munged_pid" 2>/dev/null; then
        # Not our child (munged forks): wait until it is gone or a zombie.
        for _ in $(seq 50); do
            kill -0 "$munged_pid" 2>/dev/null || break
            [ "$(awk '{print $3}' "/proc/$munged_pid/stat" 2>/dev/null)" != Z ] || break
            sleep 0.1
        done
    fi
    if [ "$rc" = 0 ] && [ "${SLURM_SMOKE_KEEP:-0}" != 1 ]; then
        rm -rf "$tmp"
    else
        echo "slurm-smoke: kept $tmp (config, state, logs and outputs)" >&2
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# --- munge ------------------------------------------------------------------------------
if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    say "munged already running: using it"
else
    mkdir -p /etc/munge /run/munge /var/log/munge /var/lib/munge
    if [ ! -f /etc/munge/munge.key ]; then
        dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null
    fi
    chown -R munge:munge /etc/munge /run/munge /var/log/munge /var/lib/munge
    chmod 400 /etc/munge/munge.key
    # munged forks; the child writes its pid to --pid-file.
    munged --force --pid-file="$tmp/munged.pid" --log-file="$tmp/munged.log" ||
        { tail_of "$tmp/munged.log"; fail "munged did not start"; }
    for _ in $(seq 50); do
        [ -s "$tmp/munged.pid" ] && break
        sleep 0.1
    done
    munged_pid=$(cat "$tmp/munged.pid" 2>/dev/null) || { tail_of "$tmp/munged.log"; fail "munged wrote no pid file"; }
    munge -n | unmunge >/dev/null 2>&1 || { tail_of "$tmp/munged.log"; fail "munged started but munge -n | unmunge fails"; }
    say "munged started (pid $munged_pid)"
fi

# --- slurm.conf, slurmctld, slurmd ----------------------------------------------------------
host=$(hostname -s)
# At least 8 slots whatever the cores (SlurmdParameters=config_overrides: slurmd does not
# check them): the tasks are tiny and single-threaded, so 4 of them start at once, and shards
# writing one sweep.json concurrently are part of the test.
cpus=$(nproc)
[ "$cpus" -ge 8 ] || cpus=8
mkdir -p "$tmp/state" "$tmp/spool"
export SLURM_CONF=$tmp/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=smoke
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmdParameters=config_overrides
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

# Fails with the daemon's log if it is gone; the caller polls.
alive() { # PID NAME LOG
    kill -0 "$1" 2>/dev/null || { tail_of "$3" "$tmp/$2.out"; fail "$2 exited during start-up"; }
}
slurmctld -D >"$tmp/slurmctld.out" 2>&1 &
ctld_pid=$!
up=""
for _ in $(seq 100); do
    alive "$ctld_pid" slurmctld "$tmp/slurmctld.log"
    if scontrol ping 2>/dev/null | grep -q 'is UP'; then up=1; break; fi
    sleep 0.2
done
[ -n "$up" ] || { tail_of "$tmp/slurmctld.log" "$tmp/slurmctld.out"; fail "slurmctld not UP after 20 s"; }
say "slurmctld up (pid $ctld_pid)"

slurmd -D >"$tmp/slurmd.out" 2>&1 &
slurmd_pid=$!
up=""
for _ in $(seq 150); do
    alive "$slurmd_pid" slurmd "$tmp/slurmd.log"
    state=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
    if [ "$state" = idle ]; then up=1; break; fi
    sleep 0.2
done
[ -n "$up" ] || {
    sinfo >&2 || true
    tail_of "$tmp/slurmd.log" "$tmp/slurmd.out" "$tmp/slurmctld.log"
    fail "node $host not idle after 30 s (state: ${state:-none})"
}
say "slurmd up (pid $slurmd_pid): node $host idle with $cpus slots; $(sinfo --version)"

# --- jobs -------------------------------------------------------------------------------
deadline=$((SECONDS + timeout_s))
# Waits until every job given (each task of an array) has ended in STATE; fails if one ends
# in another state, or at the deadline.
wait_jobs() { # STATE JOBID...
    local want=$1 id st states pending
    shift
    while :; do
        states=$(for id in "$@"; do
            scontrol -o show job "$id" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | sed 's/JobState=//'
        done | tr '\n' ' ')
        pending=""
        for st in $states; do
            case "$st" in
                "$want") ;;
                COMPLETED | FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY | BOOT_FAIL | DEADLINE | PREEMPTED)
                    scontrol -o show job "$@" >&2 || true
                    tail_of "$tmp"/*/logs/*.out
                    fail "jobs $*: expected $want, found: $states"
                    ;;
                *) pending=1 ;;
            esac
        done
        if [ -n "$states" ] && [ -z "$pending" ]; then
            return 0
        fi
        if [ "$SECONDS" -ge "$deadline" ]; then
            squeue >&2 || true
            scontrol -o show job "$@" >&2 || true
            tail_of "$tmp/slurmctld.log" "$tmp/slurmd.log"
            fail "jobs $* not all $want after $timeout_s s (states: $states)"
        fi
        sleep 0.3
    done
}
submit() { # SWEEP OUT TASKS: submit.sh; sets array_id and merge_id
    local ids
    ids=$("$root/examples/slurm/submit.sh" "$1" "$2" "$3") || fail "submit.sh $* failed"
    read -r array_id merge_id <<<"$ids"
    if [ -z "$array_id" ] || [ -z "$merge_id" ]; then fail "submit.sh printed '$ids', not two job ids"; fi
    jobs_submitted+=("$array_id" "$merge_id")
}
same() { # A B: byte for byte
    cmp "$1" "$2" >&2 || { diff "$1" "$2" | head -n 20 >&2 || true; fail "$2 differs from $1"; }
}
# The lines `saltation: shard K/N: R runs, C complete before, ...` of an array's task logs.
shard_lines() { # OUT ARRAY_ID
    cat "$1"/logs/sweep-"$2"_*.out | grep -o 'shard [0-9]*/[0-9]*: [0-9]* runs, [0-9]* complete before, [0-9]* run now ([0-9]* failed)' | sort -V
}
expect_lines() { # WHAT EXPECTED ACTUAL
    if [ "$2" != "$3" ]; then
        printf 'expected:\n%s\nfound:\n%s\n' "$2" "$3" >&2
        fail "$1"
    fi
}
tree_sum() { (cd "$1/runs" && find . -type f -print0 | sort -z | xargs -0 sha256sum) }

sweep=$root/examples/slurm/smoke.toml
say "the reference: $sweep unsharded, locally"
"$bin" sweep "$sweep" --out "$tmp/local" --shard 0/1
"$bin" merge "$tmp/local"

say "submit.sh $sweep (8 runs) in 4 tasks"
submit "$sweep" "$tmp/four" 4
a4=$array_id m4=$merge_id
wait_jobs COMPLETED "$a4" "$m4"
say "array $a4 and merge $m4 completed"
same "$tmp/local/runs.csv" "$tmp/four/runs.csv"
same "$tmp/local/points.csv" "$tmp/four/points.csv"
expect_lines "each of the 4 tasks ran its 2 runs" "$(for k in 0 1 2 3; do
    echo "shard $k/4: 2 runs, 0 complete before, 2 run now (0 failed)"
done)" "$(shard_lines "$tmp/four" "$a4")"
grep -q "1 threads" "$tmp/four/logs/sweep-${a4}_0.out" || fail "task 0 did not get --threads 1 from SLURM_CPUS_PER_TASK"
say "runs.csv and points.csv equal the unsharded sweep's, byte for byte"

before=$(tree_sum "$tmp/four")
say "at once: the array resubmitted into the finished directory, the sweep in 10 tasks," \
    "another sweep into the finished directory, a stepped array (0-6:2) and a list (1,3)"
submit "$sweep" "$tmp/four" 4
a4b=$array_id m4b=$merge_id
submit "$sweep" "$tmp/ten" 10
a10=$array_id m10=$merge_id
sed 's/^seeds = 4$/seeds = 3/; s#^base = .*#base = "'"$root"'/scenes/paper-multi.toml"#' "$sweep" >"$tmp/other.toml"
# submit.sh refuses it before queueing (sweep --check reads the directory's sweep.json); an
# array queued by hand reaches the tasks, which refuse it.
if "$root/examples/slurm/submit.sh" "$tmp/other.toml" "$tmp/four" 4 >"$tmp/other.out" 2>&1; then
    fail "submit.sh queued another sweep into the finished directory"
fi
grep -q 'holds a different sweep' "$tmp/other.out" || { cat "$tmp/other.out" >&2; fail "submit.sh did not say why it refused"; }
aother=$(sbatch --parsable --array=0-3 --output="$tmp/four/logs/sweep-%A_%a.out" \
    "$root/examples/slurm/sweep-array.sh" "$tmp/other.toml" "$tmp/four")
jobs_submitted+=("$aother")
mkdir -p "$tmp/step/logs"
astep=$(sbatch --parsable --array=0-6:2 --output="$tmp/step/logs/sweep-%A_%a.out" \
    "$root/examples/slurm/sweep-array.sh" "$sweep" "$tmp/step")
jobs_submitted+=("$astep")
mkdir -p "$tmp/list/logs"
alist=$(sbatch --parsable --array=1,3 --output="$tmp/list/logs/sweep-%A_%a.out" \
    "$root/examples/slurm/sweep-array.sh" "$sweep" "$tmp/list")
jobs_submitted+=("$alist")
wait_jobs COMPLETED "$a4b" "$m4b" "$a10" "$m10"
say "arrays $a4b, $a10 and merges $m4b, $m10 completed"
expect_lines "the resubmitted array skipped every run" "$(for k in 0 1 2 3; do
    echo "shard $k/4: 2 runs, 2 complete before, 0 run now (0 failed)"
done)" "$(shard_lines "$tmp/four" "$a4b")"
same "$tmp/local/runs.csv" "$tmp/four/runs.csv"
expect_lines "10 tasks for 8 runs: tasks 8 and 9 have none and succeed" "$(for k in 0 1 2 3 4 5 6 7 8 9; do
    if [ $k -lt 8 ]; then r=1; else r=0; fi
    echo "shard $k/10: $r runs, 0 complete before, $r run now (0 failed)"
done)" "$(shard_lines "$tmp/ten" "$a10")"
same "$tmp/local/runs.csv" "$tmp/ten/runs.csv"
same "$tmp/local/points.csv" "$tmp/ten/points.csv"
say "ok: resubmission skipped all 8 runs; 10 tasks (2 empty) merged to the same bytes"

wait_jobs FAILED "$aother"
[ "$(grep -l 'holds a different sweep' "$tmp"/four/logs/sweep-"$aother"_*.out | wc -l)" = 4 ] ||
    fail "the other sweep's tasks did not all refuse the directory"
wait_jobs COMPLETED "$astep"
"$bin" merge "$tmp/step"
same "$tmp/local/runs.csv" "$tmp/step/runs.csv"
wait_jobs FAILED "$alist"
[ "$(grep -l 'an array given as a list' "$tmp"/list/logs/sweep-"$alist"_*.out | wc -l)" = 2 ] ||
    fail "the list array's 2 tasks did not both refuse to run"
[ ! -e "$tmp/list/sweep.json" ] || fail "the list array ran a shard"
[ "$before" = "$(tree_sum "$tmp/four")" ] || fail "the resubmissions changed files under runs/"
same "$tmp/local/runs.csv" "$tmp/four/runs.csv"
say "ok: another sweep into it was refused by submit.sh and by every task of a hand-queued array (runs/ untouched);" \
    "the stepped array's 4 tasks merged to the same bytes; the list refused to run"
say "PASS in $((SECONDS - start)) s"
