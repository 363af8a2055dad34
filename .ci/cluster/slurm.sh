#!/usr/bin/env bash
# The real-Slurm test (issues 15 and 23), run by .ci/run after the test
# suite and .ci/cluster/aarch64.sh. It starts a single-node Slurm cluster
# (munged, slurmctld, slurmd from Debian's packages, every file in a
# temporary directory; no DependencyParameters, so the merge job is
# cancelled by submit.sh's own --kill-on-invalid-dep) and submits the
# shipped examples/slurm scripts unchanged, with SBATCH_EXPORT=NONE, for
# .ci/cluster/experiment.toml (reduced: --trials 3000 --replications 3,
# checkpointed every 1,000 trials, so longer than one checkpoint interval;
# 4 array tasks), shard 1 run by the cross-built aarch64 binary under qemu.
# Then the recovery path of docs/cluster.md: task 3 stops once midway (as
# a preempted or cancelled task does: the wrapper adds --halt-after, and it
# exits 130 with its checkpoint), which fails the array and cancels the
# merge; submit.sh run again finishes the pipeline (tasks 1, 2 and 4
# already finished, task 3 resumed, then the merge). The merged directory
# is compared byte for byte (diff -r, all but the lock file: every CSV,
# JSON, figure and MCAP log) with the same experiment run on one machine.
# Last, a submission with another --seed into the same IMSIM_OUT: every
# task refuses the stale shard, touching nothing, and the merge is
# cancelled. The daemons it started are stopped by pid on exit.
#
# In CI (CI=true) a cluster that cannot start is a failure with the reason;
# elsewhere, without root or Slurm, it says so and skips.
#
# Environment: IMSIM_BIN (x86-64 imsim, default $CARGO_TARGET_DIR/debug/imsim,
# target/ when unset, from `cargo test`), IMSIM_AARCH64_BIN (default
# target/aarch64-unknown-linux-gnu/debug/imsim from .ci/cluster/aarch64.sh),
# IMSIM_SLURM_PORT (slurmctld's port, default 16817; slurmd uses the next).
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$PWD
started=$(date +%s)

fail() {
    echo "slurm.sh: FAIL: $*" >&2
    exit 1
}
cannot() {
    if [ "${CI:-}" = true ]; then
        fail "$1"
    fi
    echo "slurm.sh: SKIPPED: $1 (run it as root on Debian: .ci/cluster/slurm.sh)" >&2
    exit 0
}

x86=${IMSIM_BIN:-${CARGO_TARGET_DIR:-$repo/target}/debug/imsim}
a64=${IMSIM_AARCH64_BIN:-${CARGO_TARGET_DIR:-$repo/target}/aarch64-unknown-linux-gnu/debug/imsim}
[ -x "$x86" ] || fail "no imsim binary at $x86: run cargo test --workspace first (or set IMSIM_BIN)"
[ "$(id -u)" = 0 ] || cannot "the single-node cluster needs root"
for tool in slurmctld slurmd sbatch scontrol munged munge; do
    if ! command -v "$tool" >/dev/null; then
        command -v apt-get >/dev/null || cannot "$tool is not installed and there is no apt-get"
        echo "slurm.sh: installing slurmctld slurmd slurm-client munge"
        apt-get update -q >/dev/null || fail "apt-get update failed"
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurmctld slurmd slurm-client munge >/dev/null \
            || fail "cannot install slurmctld slurmd slurm-client munge"
        break
    fi
done
if [ ! -x "$a64" ] || ! command -v qemu-aarch64 >/dev/null; then
    [ "${IMSIM_REQUIRE_AARCH64:-}" = 1 ] && fail "no aarch64 imsim at $a64 or no qemu-aarch64: .ci/cluster/aarch64.sh builds it"
    echo "slurm.sh: no aarch64 imsim at $a64: every shard runs the x86-64 binary" >&2
    a64=
fi

tmp=$(mktemp -d /tmp/imsim-slurm.XXXXXX)
mkdir -p "$tmp"/{munge,state,spool,log}
chmod 700 "$tmp/munge"
export SLURM_CONF=$tmp/slurm.conf
cleanup() {
    status=$?
    scancel --quiet --user=root 2>/dev/null || true
    local pids=()
    for pidfile in "$tmp/d.pid" "$tmp/ctld.pid" "$tmp/munge/munged.pid"; do
        if [ -s "$pidfile" ]; then
            pids+=("$(cat "$pidfile")")
            kill "${pids[-1]}" 2>/dev/null || true
        fi
    done
    # The daemons write their state while they stop: wait (up to 10 s) for
    # them to be gone before the directory is removed.
    for _ in $(seq 1 100); do
        alive=0
        for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
        [ "$alive" = 0 ] && break
        sleep 0.1
    done
    if [ "$status" = 0 ]; then
        rm -rf "$tmp" 2>/dev/null || { sleep 1; rm -rf "$tmp"; } || true
    else
        echo "slurm.sh: the cluster's files and logs are kept in $tmp" >&2
    fi
}
trap cleanup EXIT

# munge on its own socket, with the packaged key.
munged --force --socket="$tmp/munge/munge.socket" --pid-file="$tmp/munge/munged.pid" \
    --log-file="$tmp/munge/munged.log" --seed-file="$tmp/munge/munged.seed" \
    || fail "munged did not start: $(tail -3 "$tmp/munge/munged.log" 2>/dev/null)"
munge -S "$tmp/munge/munge.socket" -n | unmunge -S "$tmp/munge/munge.socket" >/dev/null \
    || fail "munge does not work: $(tail -3 "$tmp/munge/munged.log")"

host=$(hostname)
port=${IMSIM_SLURM_PORT:-16817}
cat >"$SLURM_CONF" <<CONF
ClusterName=imsim-ci
SlurmctldHost=$host
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldLogFile=$tmp/log/ctld.log
SlurmdLogFile=$tmp/log/d.log
SlurmctldPidFile=$tmp/ctld.pid
SlurmdPidFile=$tmp/d.pid
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$(nproc) RealMemory=1000 State=UNKNOWN
PartitionName=main Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -f "$SLURM_CONF" || fail "slurmctld did not start: $(tail -5 "$tmp/log/ctld.log" 2>/dev/null)"
slurmd -f "$SLURM_CONF" || fail "slurmd did not start: $(tail -5 "$tmp/log/d.log" 2>/dev/null)"
for _ in $(seq 60); do
    state=$(sinfo -h -n "$host" -o %t 2>/dev/null || true)
    [ "$state" = idle ] && break
    sleep 1
done
[ "$state" = idle ] || fail "the node is not idle after 60 s (sinfo: '$state'): $(tail -5 "$tmp/log/d.log")"
echo "slurm.sh: single-node cluster up in $(($(date +%s) - started)) s"

# Shard 1 runs the aarch64 binary; task 3 stops once midway.
touch "$tmp/stop-task-3-once"
cat >"$tmp/imsim" <<WRAP
#!/usr/bin/env bash
if [ "\${SLURM_ARRAY_TASK_ID:-}" = 3 ] && [ "\$1" = experiment ] && rm "$tmp/stop-task-3-once" 2>/dev/null; then
    echo "imsim wrapper: task 3 stops midway this once" >&2
    set -- "\$@" --halt-after 3000
fi
if [ "\${SLURM_ARRAY_TASK_ID:-}" = 1 ] && [ -n "$a64" ]; then
    echo "imsim wrapper: aarch64 binary under qemu" >&2
    exec qemu-aarch64 -L /usr/aarch64-linux-gnu "$a64" "\$@"
fi
exec "$x86" "\$@"
WRAP
chmod +x "$tmp/imsim"

export IMSIM=$tmp/imsim IMSIM_OUT=$tmp/run IMSIM_SHARDS=4 IMSIM_CPUS=1 SBATCH_EXPORT=NONE
export IMSIM_ARGS="--trials 3000 --replications 3 --checkpoint-every 1000"
file=$repo/.ci/cluster/experiment.toml
slurm_out=$IMSIM_OUT/slurm

job_state() { scontrol show job "$1" -o 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -1; }
deadline=$(($(date +%s) + ${IMSIM_SLURM_TIMEOUT:-1200}))
# Submits the pipeline (submit.sh with the environment above and "$@"
# before it); sets $array and $merge to the job ids.
submit() {
    local submitted
    submitted=$(env "$@" examples/slurm/submit.sh "$file") || fail "submit.sh failed"
    echo "$submitted"
    array=$(echo "$submitted" | sed -n 's/^shards: job \([0-9]*\).*/\1/p')
    merge=$(echo "$submitted" | sed -n 's/^merge: job \([0-9]*\).*/\1/p')
    [ -n "$array" ] && [ -n "$merge" ] || fail "no job ids in submit.sh's output"
}
# Waits for job $1 to end; fails unless it ended in state $2.
wait_for() {
    local state
    while :; do
        state=$(job_state "$1")
        case "$state" in
        PENDING | RUNNING | CONFIGURING | COMPLETING | REQUEUED | "") ;;
        "$2") break ;;
        *)
            tail -n 5 "$slurm_out"/*.out >&2 || true
            fail "job $1 ended $state, not $2 (outputs above)"
            ;;
        esac
        [ "$(date +%s)" -lt "$deadline" ] || fail "job $1 is still $state after the timeout"
        sleep 1
    done
}
# Waits until no task of array $1 is queued or running.
wait_array() {
    while squeue -h -j "$1" 2>/dev/null | grep -q .; do
        [ "$(date +%s)" -lt "$deadline" ] || fail "array $1 still has tasks after the timeout"
        sleep 1
    done
}
task_out() { echo "$slurm_out/shard-$1_$2.out"; }

# 1. The pipeline, with task 3 stopped: the merge is cancelled, not stuck.
submit
first=$array
env examples/slurm/submit.sh "$file" >/dev/null 2>"$tmp/again.err" && fail "submit.sh accepted a second submission while the first is queued"
grep -q "are still queued or running" "$tmp/again.err" || fail "submit.sh's refusal: $(cat "$tmp/again.err")"
wait_for "$merge" CANCELLED
wait_array "$first"
[ "$(job_state "${first}_3")" = FAILED ] || fail "task 3 ended $(job_state "${first}_3"), not FAILED"
[ -f "$IMSIM_OUT/shards/shard-3-of-4/checkpoint/manifest.json" ] || fail "task 3 left no checkpoint"
[ ! -e "$IMSIM_OUT/merged" ] || fail "the cancelled merge wrote $IMSIM_OUT/merged"
if [ -n "$a64" ]; then
    grep -q "aarch64 binary under qemu" "$(task_out "$first" 1)" || fail "shard 1 did not run the aarch64 binary"
fi
echo "slurm.sh: task 3 stopped, merge job $merge cancelled in $(($(date +%s) - started)) s"

# 2. The documented recovery: the same submit.sh again (throttled, to
# exercise --array=...%M).
submit IMSIM_MAX_RUNNING=3
wait_for "$merge" COMPLETED
for k in 1 2 4; do
    grep -q "shard $k/4 of this experiment is already finished" "$(task_out "$array" "$k")" \
        || fail "task $k did not find its shard finished: $(cat "$(task_out "$array" "$k")")"
done
grep -q "shard 3/4 was interrupted: resuming it" "$(task_out "$array" 3)" \
    || fail "task 3 did not resume: $(cat "$(task_out "$array" 3)")"
echo "slurm.sh: recovered: shards and merge done in $(($(date +%s) - started)) s"

# The same experiment on one machine, the same file path (experiment.json records it).
# shellcheck disable=SC2086
"$x86" experiment "$file" $IMSIM_ARGS --out "$tmp/one" >/dev/null || fail "the one-machine run failed"
diff -r -x imsim.lock "$tmp/one" "$IMSIM_OUT/merged" >&2 || fail "the merged directory differs from the one-machine run's (above)"
files=$(find "$tmp/one" -type f ! -name imsim.lock | wc -l)

# 3. Another experiment into the same IMSIM_OUT: the stale shards are
# refused by every task, untouched, and the merge is cancelled.
mv "$IMSIM_OUT/merged" "$tmp/merged"
sums() { (cd "$IMSIM_OUT/shards" && find . -type f ! -name imsim.lock -print0 | sort -z | xargs -0 md5sum); }
before=$(sums)
submit IMSIM_ARGS="$IMSIM_ARGS --seed 12"
wait_for "$merge" CANCELLED
wait_array "$array"
for k in 1 2 3 4; do
    grep -q "holds shard $k/4 of another experiment" "$(task_out "$array" "$k")" \
        || fail "task $k did not refuse the stale shard: $(cat "$(task_out "$array" "$k")")"
done
[ "$(sums)" = "$before" ] || fail "a refused task changed its shard's files"

arch=x86-64
[ -n "$a64" ] && arch=aarch64
echo "slurm.sh: OK: recovered from a stopped task; the merged run is byte-identical to one machine's ($files files; shard 1 ran on $arch); stale shards refused; in $(($(date +%s) - started)) s"
