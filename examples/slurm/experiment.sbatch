#!/usr/bin/env bash
# One shard of an imsim experiment: array task K of N runs part K of N of
# the experiment's whole replication list into $IMSIM_OUT/shards/shard-K-of-N.
# Submitted by submit.sh (sbatch --array=1-N); a requeued task (preemption,
# node failure, `scontrol requeue`) resumes from the shard's checkpoint.
#
# Environment (submit.sh sets it; sbatch passes it to the job):
#   IMSIM             the imsim command (default: imsim on PATH)
#   IMSIM_EXPERIMENT  the experiment file (default: the embedded paper matrix)
#   IMSIM_ARGS        more options for `imsim experiment`, e.g. "--trials 3000"
#   IMSIM_OUT         the run's directory (required)
#   IMSIM_SHARDS      N (default: $SLURM_ARRAY_TASK_COUNT; set it to rerun one
#                     task alone: IMSIM_SHARDS=4 sbatch --array=3 experiment.sbatch)
#SBATCH --job-name=imsim-shard
#SBATCH --requeue
#SBATCH --open-mode=append
set -euo pipefail
imsim=${IMSIM:-imsim}
n=${IMSIM_SHARDS:-$SLURM_ARRAY_TASK_COUNT}
dir="${IMSIM_OUT:?set IMSIM_OUT}/shards/shard-$((SLURM_ARRAY_TASK_ID))-of-$n"
threads=${SLURM_CPUS_PER_TASK:-1}
if [ -f "$dir/checkpoint/manifest.json" ]; then
    # Requeued after an interruption: go on where every group stopped.
    exec $imsim resume "$dir" --threads "$threads"
fi
if grep -qs '"finished": true' "$dir/shard.json"; then
    echo "$dir: already finished"
    exit 0
fi
# shellcheck disable=SC2086 # IMSIM_ARGS is a list of options
exec $imsim experiment ${IMSIM_EXPERIMENT:-} ${IMSIM_ARGS:-} \
    --shard "$((SLURM_ARRAY_TASK_ID))/$n" --threads "$threads" --out "$dir"
