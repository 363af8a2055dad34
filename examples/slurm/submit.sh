#!/usr/bin/env bash
# Submits an imsim experiment to Slurm: a job array of IMSIM_SHARDS shards
# (experiment.sbatch), then the merge (merge.sbatch) once every shard has
# succeeded. Run it on a login node:
#
#   IMSIM=$PWD/target/release/imsim examples/slurm/submit.sh experiments/paper.toml
#
# Environment (all optional):
#   IMSIM         the imsim command every job runs (default: imsim on PATH)
#   IMSIM_OUT     the run's directory (default: $PWD/out/cluster-<file stem>)
#   IMSIM_SHARDS  array tasks, one shard each (default: 4)
#   IMSIM_CPUS    CPUs (worker threads) per shard (default: 2)
#   IMSIM_ARGS    more options for `imsim experiment`, e.g. "--trials 3000 --replications 3"
# sbatch's own variables (SBATCH_PARTITION, SBATCH_TIMELIMIT, SBATCH_ACCOUNT, ...) apply to both jobs.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
export IMSIM_EXPERIMENT=${1:-${IMSIM_EXPERIMENT:-}}
name=$(basename "${IMSIM_EXPERIMENT:-paper}" .toml)
export IMSIM_OUT=${IMSIM_OUT:-$PWD/out/cluster-$name}
export IMSIM_SHARDS=${IMSIM_SHARDS:-4}
cpus=${IMSIM_CPUS:-2}
mkdir -p "$IMSIM_OUT/slurm"
array=$(sbatch --parsable --array=1-"$IMSIM_SHARDS" --cpus-per-task="$cpus" \
    --output="$IMSIM_OUT/slurm/shard-%a.out" "$here/experiment.sbatch")
array=${array%%;*}
merge=$(sbatch --parsable --dependency=afterok:"$array" --output="$IMSIM_OUT/slurm/merge.out" \
    "$here/merge.sbatch")
merge=${merge%%;*}
echo "shards: job $array (tasks 1-$IMSIM_SHARDS) into $IMSIM_OUT/shards"
echo "merge: job $merge into $IMSIM_OUT/merged"
