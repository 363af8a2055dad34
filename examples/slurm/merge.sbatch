#!/usr/bin/env bash
# Puts the shards of an imsim experiment together into $IMSIM_OUT/merged:
# byte for byte what `imsim experiment` writes on one machine. Submitted by
# submit.sh with --dependency=afterok:<the shards' array job>
# --kill-on-invalid-dep=yes: it runs only once every task of that array
# has exited 0, that is, once each shard is finished and of this very
# experiment (an idempotent task exits 0 for nothing else); if a task
# fails, Slurm cancels it instead of leaving it pending forever, and
# running submit.sh again finishes the pipeline.
#
# Environment: IMSIM (default: imsim), IMSIM_OUT (required), IMSIM_SHARDS (N, required).
#SBATCH --job-name=imsim-merge
set -euo pipefail
imsim=${IMSIM:-imsim}
n=${IMSIM_SHARDS:?set IMSIM_SHARDS}
shards=()
for k in $(seq 1 "$n"); do
    shards+=("${IMSIM_OUT:?set IMSIM_OUT}/shards/shard-$k-of-$n")
done
echo "imsim-merge: job ${SLURM_JOB_ID:-?} on $(hostname): $n shards into $IMSIM_OUT/merged"
# shellcheck disable=SC2086 # IMSIM is a list of words
exec $imsim merge "${shards[@]}" --out "$IMSIM_OUT/merged"
