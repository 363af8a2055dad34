#!/usr/bin/env bash
# Puts the shards of an imsim experiment together into $IMSIM_OUT/merged:
# byte for byte what `imsim experiment` writes on one machine. Submitted by
# submit.sh with --dependency=afterok:<the shards' array job>.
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
exec $imsim merge "${shards[@]}" --out "$IMSIM_OUT/merged"
