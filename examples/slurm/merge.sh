#!/usr/bin/env bash
# The merge job of a Slurm sweep: `saltation merge DIR [OPTION...]` once the array is done.
# submit.sh submits it with --dependency=afterok:<array job>; by hand:
#
#   sbatch --dependency=afterok:1234 --kill-on-invalid-dep=yes \
#       --output=/abs/out/logs/merge-%j.out examples/slurm/merge.sh /abs/out --fit stats.sh_over_d.mean
#
# Merge refuses a directory with missing runs (naming them), so it never averages half a
# sweep. The binary: $SALTATION, default `saltation` on PATH.
#SBATCH --job-name=saltation-merge
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
set -euo pipefail

if [ $# -lt 1 ]; then
    echo "usage: sbatch --dependency=afterok:<array job> merge.sh OUT_DIR [MERGE_OPTION...]" >&2
    exit 2
fi
out=$1
shift
saltation=${SALTATION:-saltation}
echo "merge.sh: job ${SLURM_JOB_ID:-?} on $(hostname -s): $saltation merge $out $*"
exec "$saltation" merge "$out" "$@"
