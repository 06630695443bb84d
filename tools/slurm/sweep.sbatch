#!/usr/bin/env bash
#SBATCH --job-name=hilbench-sweep
#SBATCH --cpus-per-task=1
#SBATCH --output=hilbench-sweep-%A_%a.out
#
# One shard of a `hilbench sweep` per task of a Slurm job array (docs/sweeps.md):
#
#   sbatch --array=0-(N-1) tools/slurm/sweep.sbatch OUT SCENARIO --param NAME=FROM..TO:K ... [sweep options]
#
# Task I runs `hilbench sweep ... --shard I/N --out OUT/shard-I`, on the CPUs Slurm gave it
# (--cpus-per-task, default 1). When every task has ended well, `tools/slurm/merge.sbatch OUT`
# (submitted with --dependency=afterok:JOBID) joins OUT/shard-* into OUT/merged; tools/slurm/submit
# submits both.
#
# What it reads from the environment:
#   SLURM_ARRAY_TASK_ID    the shard's index I (set by Slurm for an array task)
#   SLURM_ARRAY_TASK_COUNT the shard count N, unless SWEEP_SHARDS says it; without SWEEP_SHARDS the
#                          array must be 0-(N-1) with no step (SLURM_ARRAY_TASK_MIN = 0 and
#                          SLURM_ARRAY_TASK_MAX = N - 1), so that its tasks are the shards
#   SWEEP_SHARDS           the shard count N, to run some shards again: sbatch --array=2
#                          --export=ALL,SWEEP_SHARDS=4 tools/slurm/sweep.sbatch ... re-runs shard 2 of 4
#   SLURM_CPUS_PER_TASK    --jobs for the shard (1 if unset)
#   HILBENCH               the hilbench binary (default: hilbench on PATH)
#
# Exit status: hilbench's, except that 1 (the shard's table is complete and some points failed
# a verdict) becomes 0: failed points are the sweep's data, and the merge's exit status carries
# them, so the dependent merge still runs. 2 (bad input, a point that could not complete, a
# signal) stays a failed task: afterok then holds the merge back, and the task can be run again
# (a shard's outputs are replaced whole, so a re-run is safe).
set -euo pipefail

if [ $# -lt 2 ]; then
    echo "usage: sbatch --array=0-(N-1) $0 OUT SCENARIO --param NAME=FROM..TO:K ... [hilbench sweep options]" >&2
    exit 2
fi
out=$1
shift
if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
    echo "sweep.sbatch: not an array task (SLURM_ARRAY_TASK_ID is unset): submit with sbatch --array=0-(N-1)" >&2
    exit 2
fi
index=$SLURM_ARRAY_TASK_ID
if [ -n "${SWEEP_SHARDS:-}" ]; then
    shards=$SWEEP_SHARDS
else
    shards=${SLURM_ARRAY_TASK_COUNT:?SLURM_ARRAY_TASK_COUNT unset (Slurm older than 17.02?): set SWEEP_SHARDS}
    if [ "${SLURM_ARRAY_TASK_MIN:-0}" != 0 ] || [ "${SLURM_ARRAY_TASK_MAX:-}" != $((shards - 1)) ]; then
        echo "sweep.sbatch: the array is ${SLURM_ARRAY_TASK_MIN:-?}-${SLURM_ARRAY_TASK_MAX:-?} with $shards tasks, not 0-$((shards - 1)):" \
            "its tasks are not the shards (to run some shards again, set SWEEP_SHARDS to the shard count)" >&2
        exit 2
    fi
fi
if ! [ "$index" -lt "$shards" ] 2>/dev/null; then
    echo "sweep.sbatch: task $index is not a shard of $shards" >&2
    exit 2
fi
echo "sweep.sbatch: job ${SLURM_ARRAY_JOB_ID:-?} task $index: shard $index/$shards on ${SLURM_CPUS_PER_TASK:-1} CPU(s) of $(hostname -s) at $(date -u +%Y-%m-%dT%H:%M:%S.%3NZ)"
rc=0
"${HILBENCH:-hilbench}" sweep "$@" --shard "$index/$shards" --jobs "${SLURM_CPUS_PER_TASK:-1}" --out "$out/shard-$index" || rc=$?
if [ "$rc" = 1 ]; then
    echo "sweep.sbatch: shard $index/$shards: table complete, some points failed a verdict (the merge's exit status says so)"
    rc=0
fi
exit "$rc"
