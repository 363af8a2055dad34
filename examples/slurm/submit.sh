#!/usr/bin/env bash
# Submits an imsim experiment to Slurm: a job array of IMSIM_SHARDS shards
# (experiment.sbatch), then the merge (merge.sbatch) once every shard has
# succeeded. Run it on a login node:
#
#   IMSIM=$PWD/target/release/imsim examples/slurm/submit.sh experiments/paper.toml
#
# Running it again with the same environment is how a pipeline whose task
# failed or was cancelled is finished (a failed task cancels the merge, it
# never waits forever): every task is idempotent, so a finished shard says
# "already finished", an interrupted one resumes, a missing one runs, and a
# new merge follows. A shard of another experiment in IMSIM_OUT (e.g. from
# a submission with other IMSIM_ARGS) is refused by its task, which fails
# and cancels the merge: give each experiment its own IMSIM_OUT.
#
# Environment (all optional):
#   IMSIM              the imsim command every job runs (default: imsim on PATH)
#   IMSIM_OUT          the run's directory (default: $PWD/out/cluster-<file stem>);
#                      it must be on a file system every node sees at the same path
#   IMSIM_SHARDS       N, the shards (default: 4)
#   IMSIM_CPUS         CPUs (worker threads) per shard (default: 2)
#   IMSIM_ARGS         more options for `imsim experiment`, e.g. "--trials 3000 --replications 3"
#   IMSIM_TASKS        the array tasks to submit (default: 1-N; e.g. 3 or 2,5 to re-run only those)
#   IMSIM_MAX_RUNNING  at most this many tasks at once (sbatch --array=...%M; default: no limit)
# sbatch's own variables (SBATCH_PARTITION, SBATCH_TIMELIMIT, SBATCH_ACCOUNT,
# ...) apply to both jobs. Whatever SBATCH_EXPORT says (e.g. NONE), the jobs
# get the IMSIM_* variables above.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
export IMSIM=${IMSIM:-imsim}
export IMSIM_EXPERIMENT=${1:-${IMSIM_EXPERIMENT:-}}
name=$(basename "${IMSIM_EXPERIMENT:-paper}" .toml)
export IMSIM_OUT=${IMSIM_OUT:-$PWD/out/cluster-$name}
export IMSIM_SHARDS=${IMSIM_SHARDS:-4}
export IMSIM_ARGS=${IMSIM_ARGS:-}
cpus=${IMSIM_CPUS:-2}
refuse() {
    echo "submit.sh: $*" >&2
    exit 2
}
for var in IMSIM_SHARDS IMSIM_CPUS IMSIM_MAX_RUNNING; do
    value=${!var:-1}
    [[ $value =~ ^[1-9][0-9]*$ ]] || refuse "$var must be a positive whole number, got '$value'"
done
tasks=${IMSIM_TASKS:-1-$IMSIM_SHARDS}${IMSIM_MAX_RUNNING:+%$IMSIM_MAX_RUNNING}

# What an earlier submission into IMSIM_OUT left that would fail this one.
tag="imsim:$IMSIM_OUT"
queued=$({ squeue --me -h -o '%i|%k' 2>/dev/null || true; } | awk -F'|' -v tag="$tag" '$2 == tag { print $1 }' | tr '\n' ' ')
[ -z "$queued" ] || refuse "jobs of an earlier submission into $IMSIM_OUT are still queued or running" \
    "(${queued% }): wait for them to end (squeue --me) or scancel them, then run this again"
for summary in cells.csv variants.csv; do
    [ ! -e "$IMSIM_OUT/merged/$summary" ] || refuse "$IMSIM_OUT/merged already holds a merged experiment:" \
        "move it away first, or choose another IMSIM_OUT"
done
if compgen -G "$IMSIM_OUT/shards/shard-*-of-$IMSIM_SHARDS" >/dev/null; then
    echo "submit.sh: $IMSIM_OUT/shards holds shards of an earlier submission: the finished ones are" \
        "not run again, the interrupted ones resume; one of another experiment is refused by its task" \
        "(see $IMSIM_OUT/slurm/shard-*.out), which cancels the merge" >&2
fi

# The jobs need the IMSIM_* variables: sbatch's default (ALL) passes the
# whole environment; a narrower SBATCH_EXPORT gets them added by name.
vars=IMSIM,IMSIM_EXPERIMENT,IMSIM_ARGS,IMSIM_OUT,IMSIM_SHARDS
case ${SBATCH_EXPORT:-ALL} in
ALL | ALL,*) export=${SBATCH_EXPORT:-ALL} ;;
NONE) export=$vars ;;
*) export=$SBATCH_EXPORT,$vars ;;
esac

mkdir -p "$IMSIM_OUT/slurm"
array=$(sbatch --parsable --array="$tasks" --cpus-per-task="$cpus" --export="$export" --comment="$tag" \
    --output="$IMSIM_OUT/slurm/shard-%A_%a.out" "$here/experiment.sbatch")
array=${array%%;*}
merge=$(sbatch --parsable --dependency=afterok:"$array" --kill-on-invalid-dep=yes --export="$export" \
    --comment="$tag" --output="$IMSIM_OUT/slurm/merge-%j.out" "$here/merge.sbatch")
merge=${merge%%;*}
echo "shards: job $array (tasks $tasks) into $IMSIM_OUT/shards"
echo "merge: job $merge into $IMSIM_OUT/merged, once every task has succeeded (cancelled if one fails:" \
    "then run this command again; see $IMSIM_OUT/slurm/)"
