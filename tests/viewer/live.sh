#!/usr/bin/env bash
# The live viewer test of issue 25: an `imsim run --live 127.0.0.1:0`
# watched in the Lichtblick web build with schemas/foxglove-live-layout.json,
# in headless Chromium driven by playwright-core (tests/viewer/live.mjs:
# connected with no alert, the /eval trial count rising, the arm drawn,
# WebSocket frames rising; tests/viewer/inner-port.mjs: the server behind
# the gate on a port the browser refuses), then every file of the run
# `cmp`-compared with the same run without --live (stopped by SIGINT, which
# also stops its server, and finished by `imsim resume`); then a run that has shown one
# evaluation so far, whose axes must read as plain numbers (issue 37).
# Screenshots go to the folder it prints.
#
#   tests/viewer/live.sh            # after `cargo test --workspace` (uses its binary)
#
# Needs what tests/viewer/run.sh needs (tests/viewer/setup.sh). Bounded in
# time (every wait has a bound; 58 s to 4.3 minutes measured); every
# process it starts is stopped on exit.
set -euo pipefail
# shellcheck source=tests/viewer/setup.sh
source "$(dirname "$0")/setup.sh"
out="${IMSIM_VIEWER_OUT:-${CARGO_TARGET_DIR:-$repo/target}/viewer-live-test}"
started=$SECONDS

rm -rf "$out"
mkdir -p "$out"
# Two tp replications of 40,000 trials, one group each. Replication 0 is
# shown, paced at 200 × real time (4,000 moves a second, an evaluation
# every few seconds: it would take about 2 minutes, longer than the page
# needs even under load); replication 1 runs at full speed. Once the page
# checks are done the watched run is stopped with SIGINT (it checkpoints,
# and its server stops) and finished with `imsim resume`.
args=(run --condition tp --replications 2 --trials 40000 --group-size 1 --threads 2 --log trials)
"$bin" "${args[@]}" --out "$out/plain" > "$out/plain.txt"

pid=""
stop() {
  if [ -n "$pid" ] && kill -0 "$pid" 2> /dev/null; then
    kill -KILL "$pid" 2> /dev/null || true
  fi
}
trap stop EXIT
# The port imsim (pid $pid) printed on stderr ($1), once it serves.
port_of() {
  local port=""
  for _ in $(seq 1 300); do
    port="$(sed -n 's|.*live view on ws://127\.0\.0\.1:\([0-9]*\).*|\1|p' "$1" | head -1)"
    [ -n "$port" ] && break
    kill -0 "$pid" 2> /dev/null || break
    sleep 0.1
  done
  [ -n "$port" ] || { echo "live viewer test: FAIL: no port line from imsim: $(cat "$1")" >&2; exit 1; }
  echo "$port"
}
# SIGINT to imsim (pid $pid, stderr in $1): the groups checkpoint, the
# server stops, exit code 130 (bounded).
interrupt() {
  kill -0 "$pid" 2> /dev/null || { echo "live viewer test: FAIL: the run ended before the page checks: $(cat "$1")"; exit 1; }
  kill -INT "$pid"
  for _ in $(seq 1 600); do
    kill -0 "$pid" 2> /dev/null || break
    sleep 0.1
  done
  local status=0
  wait "$pid" || status=$?
  pid=""
  if [ "$status" != 130 ] || ! grep -q "interrupted by SIGINT" "$1"; then
    echo "live viewer test: FAIL: SIGINT: exit code $status (want 130): $(cat "$1")"
    exit 1
  fi
}
"$bin" "${args[@]}" --out "$out/live" --live 127.0.0.1:0 --live-replication 0 --live-pace 200 \
  > "$out/live.txt" 2> "$out/live.err" &
pid=$!
port="$(port_of "$out/live.err")"
echo "live viewer test: imsim (pid $pid) serves ws://127.0.0.1:$port; screenshots in $out/screenshots"

page=0
IMSIM_LIVE_PORT="$port" IMSIM_LIVE_TRIALS=40000 IMSIM_VIEWER_DIR="$viewer" IMSIM_VIEWER_OUT="$out/screenshots" \
  IMSIM_CHROMIUM="$chromium" timeout 200 node "$here/live.mjs" || page=$?
# The server behind the gate, on a port no browser opens (issue 38).
IMSIM_LIVE_PID="$pid" IMSIM_LIVE_PORT="$port" IMSIM_CHROMIUM="$chromium" \
  timeout 100 node "$here/inner-port.mjs" || page=$?
interrupt "$out/live.err"
echo "ok   SIGINT stopped the watched run (exit code 130, checkpointed) and its server"
"$bin" resume "$out/live" > "$out/resume.txt"
[ "$page" = 0 ] || { echo "live viewer test: FAIL: the page checks failed"; exit 1; }

# Every file of the watched run is the unwatched run's (the lock holds a pid).
failed=0
files=0
while IFS= read -r f; do
  files=$((files + 1))
  if ! cmp -s "$out/plain/$f" "$out/live/$f"; then
    echo "FAIL $f differs with --live"
    failed=1
  fi
done < <(cd "$out/plain" && find . -type f ! -name imsim.lock | sort)
[ "$(cd "$out/live" && find . -type f ! -name imsim.lock | wc -l)" = "$files" ] \
  || { echo "FAIL the watched run wrote other files"; failed=1; }
[ "$failed" = 0 ] || exit 1
echo "ok   the $files files of the watched run (results.json, replications.csv, evaluations.parquet, curves.png, every log), interrupted and resumed, are the unwatched run's, byte for byte"

# Issue 37: a run that has shown one evaluation (trial 0) so far. Paced at
# 1 x real time (20 moves a second), its next evaluation is minutes away.
"$bin" run --condition tp --replications 1 --trials 2000 --out "$out/one" \
  --live 127.0.0.1:0 --live-pace 1 > "$out/one.txt" 2> "$out/one.err" &
pid=$!
port="$(port_of "$out/one.err")"
echo "live viewer test: imsim (pid $pid) serves ws://127.0.0.1:$port, one evaluation so far"
IMSIM_LIVE_ONE=1 IMSIM_LIVE_PORT="$port" IMSIM_LIVE_TRIALS=2000 IMSIM_VIEWER_DIR="$viewer" \
  IMSIM_VIEWER_OUT="$out/screenshots" IMSIM_CHROMIUM="$chromium" timeout 200 node "$here/live.mjs" || page=$?
interrupt "$out/one.err"
[ "$page" = 0 ] || { echo "live viewer test: FAIL: the page checks of one evaluation failed"; exit 1; }
echo "live viewer test: every check passed in $((SECONDS - started)) s"
