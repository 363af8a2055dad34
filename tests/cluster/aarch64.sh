#!/usr/bin/env bash
# x86-64 = aarch64 (issue 15), run by .ci/run after the test suite: cross-
# builds the test binary and the `imsim` binary it spawns for
# aarch64-unknown-linux-gnu (one build, the test profile: opt-level 3, so
# no second dependency build for a release binary), and runs the golden and
# determinism tests under qemu-aarch64 (binfmt_misc is not mounted on the CI
# machines: cargo runs the test binary through the target's RUNNER, and the
# tests spawn `imsim` through IMSIM_TEST_RUNNER, see tests/common). The
# golden digests, including the one of a replication that faults on purpose
# (NaN canonicalised), are the x86-64 ones. tests/cluster/slurm.sh then runs
# one Slurm shard with the aarch64 `imsim` built here
# (target/aarch64-unknown-linux-gnu/debug/imsim).
#
# Installs what is missing (as root, with apt-get): the rustup target,
# gcc-aarch64-linux-gnu, libc6-dev-arm64-cross, qemu-user.
set -euo pipefail
cd "$(dirname "$0")/../.."
target=aarch64-unknown-linux-gnu
started=$(date +%s)

fail() {
    echo "aarch64.sh: FAIL: $*" >&2
    exit 1
}

rustup target list --installed | grep -qx "$target" || rustup target add "$target" || fail "cannot add the rustup target $target"
if ! command -v aarch64-linux-gnu-gcc >/dev/null || ! command -v qemu-aarch64 >/dev/null \
    || [ ! -e /usr/aarch64-linux-gnu/lib/libc.so.6 ]; then
    [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null \
        || fail "needs gcc-aarch64-linux-gnu, libc6-dev-arm64-cross and qemu-user (install them as root)"
    apt-get update -q >/dev/null || fail "apt-get update failed"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user \
        >/dev/null || fail "cannot install gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user"
fi

runner="qemu-aarch64 -L /usr/aarch64-linux-gnu"
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER=$runner
export IMSIM_TEST_RUNNER=$runner
cargo test --target "$target" --test tests --no-run
built=$(date +%s)
echo "aarch64.sh: cross-built in $((built - started)) s"
cargo test --target "$target" --test tests -- golden determinism
echo "aarch64.sh: OK: golden and determinism tests pass on aarch64 (qemu) in $(($(date +%s) - built)) s"
