#!/usr/bin/env bash
# x86-64 = aarch64 (issue 15), run by .ci/run after the test suite:
# cross-builds the `imsim` binary for aarch64-unknown-linux-gnu (the test
# profile, opt-level 3, binary only: no dev-dependencies), then runs the
# golden runs of every condition (2 replications × 3,000 trials, master seed
# 1, η_p = 0.05, evaluations every 500 trials) and a replication that faults
# on purpose (a critic learning rate of 1e300: inf - inf, a NaN whose bits
# differ between x86 SSE and aarch64) with both binaries, the aarch64 one
# under qemu-aarch64 on 2 threads in groups of 1, the x86-64 one on 1
# thread, and compares every `replications.csv` (each row's state digest,
# trials to criterion, performance, fault) and every log's message digest
# byte for byte. The runs are those of tests/golden.rs (the same inits and
# parameters, but for `random`'s seeds), so the aarch64 state digests are
# also checked against its table, GOLDEN and FAULT_GOLDEN: the golden test,
# through the binary, on aarch64. .ci/cluster/slurm.sh then runs one Slurm shard with the binary
# built here (target/aarch64-unknown-linux-gnu/debug/imsim).
#
# Why the binary and not the test binary under qemu: the test binary needs
# every dev-dependency (criterion, jsonschema, png, prost) cross-built too;
# it took 17 to 39 min on the shared 2-core machine, the binary alone about
# half of that.
#
# Needs the x86-64 binary `cargo test` built (target/debug/imsim, or
# IMSIM_X86_BIN); honours CARGO_TARGET_DIR.
# Installs what is missing (as root, with apt-get): the rustup target,
# gcc-aarch64-linux-gnu, libc6-dev-arm64-cross, qemu-user.
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$(pwd)
target=aarch64-unknown-linux-gnu
started=$(date +%s)

fail() {
    echo "aarch64.sh: FAIL: $*" >&2
    exit 1
}

tdir=${CARGO_TARGET_DIR:-$repo/target}
x86=${IMSIM_X86_BIN:-$tdir/debug/imsim}
[ -x "$x86" ] || fail "no x86-64 imsim at $x86: run cargo test --workspace first"
rustup target list --installed | grep -qx "$target" || rustup target add "$target" || fail "cannot add the rustup target $target"
if ! command -v aarch64-linux-gnu-gcc >/dev/null || ! command -v qemu-aarch64 >/dev/null \
    || [ ! -e /usr/aarch64-linux-gnu/lib/libc.so.6 ]; then
    [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null \
        || fail "needs gcc-aarch64-linux-gnu, libc6-dev-arm64-cross and qemu-user (install them as root)"
    apt-get update -q >/dev/null || fail "apt-get update failed"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user \
        >/dev/null || fail "cannot install gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user"
fi

export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
# Line tables only, not full debug info: a cold cross-build took 1,483 CPU
# seconds instead of 1,930 (−23%) on the shared 2-core machine; the code is
# the same (debug info does not change what is computed).
CARGO_PROFILE_TEST_DEBUG=line-tables-only cargo build --profile test --target "$target" --bin imsim
a64=$tdir/$target/debug/imsim
file "$a64" 2>/dev/null | grep -q aarch64 || [ ! -x /usr/bin/file ] || fail "$a64 is not an aarch64 binary"
built=$(date +%s)
echo "aarch64.sh: cross-built in $((built - started)) s"

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
a64run() { qemu-aarch64 -L /usr/aarch64-linux-gnu "$a64" "$@"; }
x86run() { "$x86" "$@"; }

# Runs one golden run with both binaries and compares what they wrote.
# $1: a name; the rest: `imsim run` arguments.
both() {
    local name=$1
    shift
    local x="$tmp/x86-$name" a="$tmp/a64-$name" xs=0 as=0
    x86run run "$@" --threads 1 --out "$x" >"$x.out" 2>&1 || xs=$?
    a64run run "$@" --threads 2 --group-size 1 --out "$a" >"$a.out" 2>&1 || as=$?
    [ "$xs" = "$as" ] || fail "$name: exit code $xs on x86-64, $as on aarch64 ($(tail -1 "$a.out"))"
    [ -s "$x/replications.csv" ] || fail "$name: no replications.csv ($(tail -1 "$x.out"))"
    cmp -s "$x/replications.csv" "$a/replications.csv" || {
        diff "$x/replications.csv" "$a/replications.csv" >&2
        fail "$name: replications.csv differs between x86-64 and aarch64 (above)"
    }
    local logs=0
    for log in $(cd "$x" && find logs -name '*.mcap' | sort); do
        local dx da
        dx=$(x86run inspect "$x/$log" | grep '^messages')
        da=$(x86run inspect "$a/$log" | grep '^messages')
        [ "$dx" = "$da" ] || fail "$name: $log: $dx on x86-64, $da on aarch64"
        logs=$((logs + 1))
    done
    [ "$logs" -gt 0 ] || fail "$name: no logs"
    echo "aarch64.sh: $name: replications.csv and $logs logs identical (exit code $xs)"
}

# The digest column of a run's replications.csv, one per line, as 0x… .
digests() {
    awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "digest") c = i; next } { print "0x" $c }' "$1"
}

# Checks the aarch64 digests of run $1 against golden.rs: $2 is the table's
# condition name ("" for FAULT_GOLDEN).
golden_check() {
    local got want
    got=$(digests "$tmp/a64-$1/replications.csv" | tr '\n' ' ')
    if [ -n "$2" ]; then
        want=$(grep -o "(\"$2\", [0-9], 0x[0-9a-f]*)" tests/golden.rs | sed 's/.*, //; s/)//' | tr '\n' ' ')
    else
        want="$(grep -o 'FAULT_GOLDEN: u64 = 0x[0-9a-f_]*' tests/golden.rs | sed 's/.*= //; s/_//g') "
    fi
    [ -n "$want" ] || fail "$1: no golden digests in tests/golden.rs"
    [ "$got" = "$want" ] || fail "$1: aarch64 digests $got, tests/golden.rs has $want"
}

golden=(--replications 2 --trials 3000 --seed 1 --predictor-lr 0.05 --set evaluation.every=500)
for c in sap sp sap-td sp-td tp random tp-pi; do
    both "$c" --condition "$c" "${golden[@]}"
    # golden.rs seeds `random` with η_p = 0.05; `imsim run` with 0 (it has no
    # predictor): its aarch64 bits are compared with x86-64's only.
    [ "$c" = random ] || golden_check "$c" "$c"
done
both fault --condition tp --replications 1 --trials 3000 --seed 1 --predictor-lr 0.05 \
    --set evaluation.every=500 --set expert.critic_lr=1e300
grep -qi 'non-finite' "$tmp/x86-fault/replications.csv" \
    || fail "the fault run did not fault (replications.csv has no fault)"
golden_check fault ""
echo "aarch64.sh: OK: every condition and a faulting replication give the same bits on aarch64 (qemu) as on x86-64 and as tests/golden.rs, in $(($(date +%s) - built)) s after a $((built - started)) s build"
