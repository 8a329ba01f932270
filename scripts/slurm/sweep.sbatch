#!/bin/bash
# One shard of a phaseswarm sweep per array task.
#
#   sbatch --array=0-7 scripts/slurm/sweep.sbatch SWEEP.toml OUTDIR [more `phaseswarm sweep` flags]
#
# Task K of N runs `phaseswarm sweep SWEEP.toml --shard K/N --out OUTDIR/shard-K-of-N`, with
# K = $SLURM_ARRAY_TASK_ID (counted from the array's first index) and N = $SLURM_ARRAY_TASK_COUNT,
# and as many parallel runs as the task has CPUs (--cpus-per-task). The array must be one
# contiguous range with step 1 (0-7, or 1-8; not 0-7:2 or 0,3,5). A task that is requeued or
# submitted again resumes: runs already in its runs.csv are skipped. When every task has
# finished, combine the shards:
#
#   phaseswarm merge OUTDIR/shard-*-of-N --out OUTDIR/merged
#
# (scripts/slurm/submit.sh submits both, the merge as a job that waits for the array.)
# The phaseswarm binary is $PHASESWARM if set, else `phaseswarm` on the PATH.
#
#SBATCH --job-name=phaseswarm-sweep
#SBATCH --cpus-per-task=1
#SBATCH --output=phaseswarm-sweep-%A_%a.out

set -euo pipefail

if [ $# -lt 2 ]; then
  echo "usage: sbatch --array=0-(N-1) $0 SWEEP.toml OUTDIR [phaseswarm sweep flags]" >&2
  exit 2
fi
sweep=$1
out=$2
shift 2

: "${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array=0-(N-1)}"
: "${SLURM_ARRAY_TASK_COUNT:?not an array task: submit with sbatch --array=0-(N-1)}"
if [ "${SLURM_ARRAY_TASK_STEP:-1}" != 1 ]; then
  echo "the array must have step 1 (got ${SLURM_ARRAY_TASK_STEP})" >&2
  exit 2
fi
k=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
n=$SLURM_ARRAY_TASK_COUNT
jobs=${SLURM_CPUS_PER_TASK:-1}

mkdir -p "$out"
exec "${PHASESWARM:-phaseswarm}" sweep "$sweep" --shard "$k/$n" --jobs "$jobs" \
  --out "$out/shard-$k-of-$n" "$@"
