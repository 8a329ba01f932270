#!/usr/bin/env bash
# Submit a phaseswarm sweep to Slurm as an N-task array, and its merge as a job that starts when
# every task has succeeded.
#
#   scripts/slurm/submit.sh SWEEP.toml OUTDIR N [sbatch options, e.g. --partition=short --cpus-per-task=4]
#
# Results: OUTDIR/shard-K-of-N/ per task, OUTDIR/merged/ (runs.csv, summary.csv, plots/, …) at the end.
# Uses $PHASESWARM (default: `phaseswarm` on the PATH) on the compute nodes; OUTDIR must be on a
# file system every node sees.
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: $0 SWEEP.toml OUTDIR N [sbatch options]" >&2
  exit 2
fi
sweep=$1
out=$2
n=$3
shift 3
case $n in '' | *[!0-9]* | 0) echo "N must be a positive integer, got '$n'" >&2; exit 2 ;; esac
here=$(cd "$(dirname "$0")" && pwd)
bin=${PHASESWARM:-phaseswarm}
mkdir -p "$out"
array=$(sbatch --parsable --array=0-$((n - 1)) --output="$out/slurm-%A_%a.out" "$@" \
  "$here/sweep.sbatch" "$sweep" "$out")
array=${array%%;*}
merge=$(sbatch --parsable --dependency=afterok:"$array" --job-name=phaseswarm-merge \
  --output="$out/slurm-merge-%j.out" "$@" \
  --wrap "$(printf '%q merge %q/shard-*-of-%d --out %q' "$bin" "$out" "$n" "$out/merged")")
echo "submitted array job $array ($n tasks) and merge job $merge; results in $out/merged"
