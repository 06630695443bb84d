#!/usr/bin/env bash
#SBATCH --job-name=hilbench-sweep-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=hilbench-sweep-merge-%j.out
#
# Joins the shards tools/slurm/sweep.sbatch wrote under OUT into OUT/merged (docs/sweeps.md):
#
#   sbatch --dependency=afterok:ARRAY_JOB_ID --kill-on-invalid-dep=yes tools/slurm/merge.sbatch OUT
#
# It names every folder OUT/shard-* it finds; `hilbench sweep merge` reads in their grid.json how
# many shards the grid has, so a shard whose folder is missing is named and the merge refused.
# Environment: HILBENCH, the hilbench binary (default: hilbench on PATH).
#
# Exit status: hilbench sweep merge's: 0 every point passed, 1 the merged table is written and
# some points failed a verdict, 2 refused (a shard missing, repeated, of another grid or not
# finished: nothing written) or a point that could not complete.
set -euo pipefail

if [ $# -ne 1 ]; then
    echo "usage: sbatch --dependency=afterok:JOBID $0 OUT" >&2
    exit 2
fi
out=$1
shopt -s nullglob
shards=("$out"/shard-*)
if [ ${#shards[@]} = 0 ]; then
    echo "merge.sbatch: no shard folders in $out (expected $out/shard-0 ...)" >&2
    exit 2
fi
echo "merge.sbatch: job ${SLURM_JOB_ID:-?}: merging ${#shards[@]} shard folders of $out at $(date -u +%Y-%m-%dT%H:%M:%S.%3NZ)"
rc=0
"${HILBENCH:-hilbench}" sweep merge "${shards[@]}" --out "$out/merged" || rc=$?
echo "merge.sbatch: ended at $(date -u +%Y-%m-%dT%H:%M:%S.%3NZ) with exit status $rc"
exit "$rc"
