#!/usr/bin/env bash
# One shard of an imsim experiment: array task K of N runs part K of N of
# the experiment's whole replication list into $IMSIM_OUT/shards/shard-K-of-N.
# Submitted by submit.sh (sbatch --array=1-N).
#
# It only runs the command: `imsim experiment FILE --shard K/N --out DIR`
# is idempotent. Run again (a requeue after preemption or a node failure,
# `scontrol requeue`, submit.sh run again), it resumes DIR's checkpoint,
# says "already finished" (exit 0) when DIR holds this very shard finished,
# and refuses (exit 2, DIR untouched) a shard of another experiment or
# another K/N in DIR, e.g. one left by a submission with other IMSIM_ARGS.
# `exec`: SIGTERM (preemption, scancel, the time limit) reaches imsim
# alone, once; it checkpoints every group and exits 143.
#
# Environment (submit.sh sets it and passes it to the job):
#   IMSIM             the imsim command (default: imsim on PATH)
#   IMSIM_EXPERIMENT  the experiment file (default: the embedded paper matrix)
#   IMSIM_ARGS        more options for `imsim experiment`, e.g. "--trials 3000"
#   IMSIM_OUT         the run's directory (required), on a file system every node shares
#   IMSIM_SHARDS      N (default: $SLURM_ARRAY_TASK_COUNT)
#SBATCH --job-name=imsim-shard
#SBATCH --requeue
#SBATCH --open-mode=append
set -euo pipefail
imsim=${IMSIM:-imsim}
k=$SLURM_ARRAY_TASK_ID
n=${IMSIM_SHARDS:-$SLURM_ARRAY_TASK_COUNT}
dir="${IMSIM_OUT:?set IMSIM_OUT}/shards/shard-$k-of-$n"
threads=${SLURM_CPUS_PER_TASK:-1}
echo "imsim-shard: job ${SLURM_ARRAY_JOB_ID:-?}_$k (shard $k/$n) on $(hostname) into $dir"
# shellcheck disable=SC2086 # IMSIM and IMSIM_ARGS are lists of words
exec $imsim experiment ${IMSIM_EXPERIMENT:-} ${IMSIM_ARGS:-} \
    --shard "$k/$n" --threads "$threads" --out "$dir"
