#!/usr/bin/env bash
# The viewer test of issue 13: writes a fresh imsim log and opens it with
# schemas/foxglove-layout.json in the Lichtblick web build, in headless
# Chromium driven by playwright-core, checking what a person would check
# (tests/viewer/viewer.mjs). Screenshots go to the folder it prints.
#
#   tests/viewer/run.sh            # after `cargo test --workspace` (uses its binary)
#
# Needs: the Lichtblick build at $IMSIM_VIEWER_DIR (default
# <repo>/../shared/viewer/lichtblick-web), Node.js with npm, and Chromium
# (/usr/bin/chromium, Debian's `chromium`; installed here when missing and
# running as root). In CI (CI=true) a missing piece fails the test; outside
# CI it says what is missing and skips.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
viewer="${IMSIM_VIEWER_DIR:-$repo/../shared/viewer/lichtblick-web}"
out="${IMSIM_VIEWER_OUT:-$repo/target/viewer-test}"

missing() {
  if [ "${CI:-}" = "true" ]; then
    echo "viewer test: FAIL: $1" >&2
    exit 1
  fi
  echo "viewer test: skipped: $1"
  echo "  To run it: put the Lichtblick web build (../shared/viewer/README.md) at $viewer or set"
  echo "  IMSIM_VIEWER_DIR, install Chromium (apt-get install chromium fonts-dejavu-core) and"
  echo "  Node.js, then run tests/viewer/run.sh (CI=true makes a missing piece a failure)."
  exit 0
}

[ -f "$viewer/index.html" ] || missing "no Lichtblick web build at $viewer"
command -v npm > /dev/null || missing "no npm (Node.js)"
chromium="${IMSIM_CHROMIUM:-/usr/bin/chromium}"
if [ ! -x "$chromium" ]; then
  if [ "$(id -u)" = "0" ] && command -v apt-get > /dev/null; then
    echo "viewer test: installing Chromium (Debian's chromium)"
    apt-get install -y -q chromium fonts-dejavu-core > /dev/null \
      || { apt-get update -q > /dev/null && apt-get install -y -q chromium fonts-dejavu-core > /dev/null; }
  fi
  [ -x "$chromium" ] || missing "no Chromium at $chromium"
fi

# playwright-core from the lockfile (no browser download: it drives $chromium).
if [ ! -d "$here/node_modules/playwright-core" ]; then
  (cd "$here" && npm ci --no-audit --no-fund --loglevel=error)
fi

# The binary `cargo test --workspace` built, or a fresh build of it.
bin="${IMSIM_BIN:-$repo/target/debug/imsim}"
if [ ! -x "$bin" ]; then
  (cd "$repo" && cargo build --quiet)
fi

# A small fresh log: 20,000 trials with the arm sampled every 200 trials.
rm -rf "$out"
mkdir -p "$out"
"$bin" run --condition tp --replications 1 --trials 20000 --log steps --log-every 200 \
  --out "$out/run" --force > "$out/run.txt"
log="$out/run/logs/tp/lr-0.05/rep-0.mcap"

echo "viewer test: screenshots in $out/screenshots"
IMSIM_BIN="$bin" IMSIM_VIEWER_DIR="$viewer" IMSIM_VIEWER_LOG="$log" \
  IMSIM_VIEWER_OUT="$out/screenshots" IMSIM_CHROMIUM="$chromium" \
  node "$here/viewer.mjs"
