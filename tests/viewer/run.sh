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
# shellcheck source=tests/viewer/setup.sh
source "$(dirname "$0")/setup.sh"
out="${IMSIM_VIEWER_OUT:-${CARGO_TARGET_DIR:-$repo/target}/viewer-test}"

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
