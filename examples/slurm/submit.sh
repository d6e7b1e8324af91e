#!/usr/bin/env bash
# Submits a saltation sweep to Slurm: a job array of TASKS shards (sweep-array.sh), then a
# merge job (merge.sh) that runs once every task has succeeded.
#
#   examples/slurm/submit.sh SWEEP.toml OUT_DIR TASKS [MERGE_OPTION...]
#   examples/slurm/submit.sh scenes/sweeps/beta-cap.toml runs/beta-cap 8 --fit stats.sh_over_d.mean
#
# Environment:
#   SALTATION      the binary (default: `saltation` on PATH), resolved to an absolute path
#                  here and passed to the jobs, so compute nodes must see the same path
#   CPUS_PER_TASK  cores (and worker threads) per array task (default 1)
#   ARRAY_LIMIT    at most this many array tasks at once (sbatch --array=0-N%LIMIT)
#   SBATCH_OPTS    extra sbatch options for both jobs, e.g. "--partition=short --time=1:00:00"
#                  (sbatch's own SBATCH_PARTITION, SBATCH_ACCOUNT, SBATCH_TIMELIMIT work too)
#
# Prints the two job ids on stdout ("ARRAY_ID MERGE_ID"), the rest on stderr. Logs go to
# OUT_DIR/logs/. Submitting again with the same arguments resumes: complete runs are skipped.
set -euo pipefail

usage() {
    echo "usage: submit.sh SWEEP.toml OUT_DIR TASKS [MERGE_OPTION...]" >&2
    exit 2
}
[ $# -ge 3 ] || usage
sweep_file=$1
out=$2
tasks=$3
shift 3
case "$tasks" in
    '' | *[!0-9]* | 0*) echo "submit.sh: TASKS = '$tasks': must be a positive integer" >&2; exit 2 ;;
esac
# Slurm's largest MaxArraySize is 4000001 (indices 0-4000000); checked as text first, as bash's
# arithmetic wraps past 2^63 (trial 19: 99999999999999999999 tasks became --array=0-7766...).
if [ ${#tasks} -gt 7 ] || [ "$tasks" -gt 4000001 ]; then
    echo "submit.sh: TASKS = '$tasks': must be a positive integer at most 4000001 (Slurm's largest MaxArraySize)" >&2
    exit 2
fi
# sbatch processes no replacement symbol at all in an --output path with a backslash (man
# sbatch, "\\"): every task would write one log file. Refused before anything is made.
case "$out" in /*) out_abs=$out ;; *) out_abs=$PWD/$out ;; esac
case "$out_abs" in
    *\\*) echo "submit.sh: OUT_DIR = '$out_abs' has a backslash (sbatch would then name every task's log alike)" >&2; exit 2 ;;
esac
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

saltation=${SALTATION:-saltation}
if ! bin=$(command -v "$saltation"); then
    echo "submit.sh: SALTATION = '$saltation': not found (set SALTATION=/path/to/saltation)" >&2
    exit 2
fi
bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")
case "$bin" in
    *,*) echo "submit.sh: the binary's path '$bin' has a comma (sbatch --export cannot pass it)" >&2; exit 2 ;;
esac
[ -f "$sweep_file" ] || { echo "submit.sh: sweep file '$sweep_file' not found" >&2; exit 2; }
sweep_file=$(cd "$(dirname "$sweep_file")" && pwd)/$(basename "$sweep_file")

# Check the sweep here, before anything is queued: a bad sweep file fails now, not in every task.
check=$("$bin" sweep "$sweep_file" --out "$out" --check --shard 0/1) || exit 1
summary=$(printf '%s\n' "$check" | tail -n 1)
runs=$(printf '%s\n' "$summary" | sed -n 's/.* = \([0-9]*\) runs;.*/\1/p')
echo "submit.sh: $sweep_file: ${summary#ok: }" >&2
if [ -n "$runs" ] && [ "$tasks" -gt "$runs" ]; then
    echo "submit.sh: note: $tasks tasks for $runs runs: tasks $runs-$((tasks - 1)) have none" >&2
fi

# And the merge options, against the statistics the sweep's runs will have: a misspelt --fit
# fails now, not in the merge job after every task has run.
"$bin" merge "$out" --check "$sweep_file" "$@" >/dev/null || exit 1

mkdir -p "$out/logs"
out=$(cd "$out" && pwd)
cpus=${CPUS_PER_TASK:-1}
# sbatch expands %j, %A, … anywhere in --output, the directory part too: a literal % of OUT_DIR
# is written %% there (trial 19: every task of an OUT_DIR with "%j" failed at launch).
logs=${out//%/%%}/logs
array="0-$((tasks - 1))${ARRAY_LIMIT:+%$ARRAY_LIMIT}"
extra=()
if [ -n "${SBATCH_OPTS:-}" ]; then
    read -r -a extra <<<"$SBATCH_OPTS"
fi

array_id=$(sbatch --parsable ${extra[@]+"${extra[@]}"} \
    --array="$array" --ntasks=1 --cpus-per-task="$cpus" \
    --export="ALL,SALTATION=$bin" \
    --output="$logs/sweep-%A_%a.out" \
    "$here/sweep-array.sh" "$sweep_file" "$out")
array_id=${array_id%%;*}
merge_id=$(sbatch --parsable ${extra[@]+"${extra[@]}"} \
    --dependency="afterok:$array_id" --kill-on-invalid-dep=yes \
    --export="ALL,SALTATION=$bin" \
    --output="$logs/merge-%j.out" \
    "$here/merge.sh" "$out" "$@")
merge_id=${merge_id%%;*}

echo "submit.sh: array job $array_id ($tasks tasks, $cpus cpus each), merge job $merge_id after it" >&2
echo "submit.sh: logs in $out/logs/; results in $out/runs.csv and $out/points.csv" >&2
echo "$array_id $merge_id"
