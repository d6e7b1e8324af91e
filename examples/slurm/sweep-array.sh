#!/usr/bin/env bash
# One task of a Slurm job array running a saltation sweep. submit.sh submits it; by hand:
#
#   sbatch --array=0-3 --cpus-per-task=4 --output=/abs/out/logs/sweep-%A_%a.out \
#       examples/slurm/sweep-array.sh /abs/sweep.toml /abs/out
#
# Each task runs `saltation sweep FILE --out DIR` without --shard: the binary takes its shard
# from SLURM_ARRAY_TASK_ID/_MIN/_MAX/_STEP (task i of 0-(N-1) runs the runs whose index is
# i mod N; a stepped range 0-14:2 works the same way)
# and skips runs already complete in DIR, so resubmitting the array resumes a sweep. Worker
# threads: SLURM_CPUS_PER_TASK when set. The binary: $SALTATION, default `saltation` on PATH.
#
# The array must be a range (0-7, or 0-14:2), not a list (1,3): a list's task ids do not say
# which shard they are, and the binary refuses it. To redo failed tasks, resubmit the whole
# range: complete runs are skipped.
#SBATCH --job-name=saltation-sweep
set -euo pipefail

if [ $# -ne 2 ]; then
    echo "usage: sbatch --array=0-<N-1> sweep-array.sh SWEEP.toml OUT_DIR" >&2
    exit 2
fi
file=$1
out=$2
saltation=${SALTATION:-saltation}

if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
    echo "sweep-array.sh: not a Slurm array task (no SLURM_ARRAY_TASK_ID): submit it with" \
        "sbatch --array=0-<N-1>, or use examples/slurm/submit.sh" >&2
    exit 2
fi
min=${SLURM_ARRAY_TASK_MIN:-0}
max=${SLURM_ARRAY_TASK_MAX:-}

threads=()
if [ -n "${SLURM_CPUS_PER_TASK:-}" ]; then
    threads=(--threads "$SLURM_CPUS_PER_TASK")
fi
echo "sweep-array.sh: task $SLURM_ARRAY_TASK_ID of array ${SLURM_ARRAY_JOB_ID:-?}" \
    "($min-${max:-?}) on $(hostname -s), ${SLURM_CPUS_PER_TASK:-all} threads:" \
    "$saltation sweep $file --out $out"
exec "$saltation" sweep "$file" --out "$out" ${threads[@]+"${threads[@]}"}
