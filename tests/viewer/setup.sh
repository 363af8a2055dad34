# Sourced by the viewer tests (run.sh, live.sh): finds or installs what
# they need and sets `here`, `repo`, `viewer` (the Lichtblick build),
# `chromium` and `bin` (the imsim binary). In CI (CI=true) a missing piece
# fails the test; outside CI it says what is missing and skips (exit 0).
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
viewer="${IMSIM_VIEWER_DIR:-$repo/../shared/viewer/lichtblick-web}"
test_name="$(basename "$0")"

missing() {
  if [ "${CI:-}" = "true" ]; then
    echo "viewer test $test_name: FAIL: $1" >&2
    exit 1
  fi
  echo "viewer test $test_name: skipped: $1"
  echo "  To run it: put the Lichtblick web build (../shared/viewer/README.md) at $viewer or set"
  echo "  IMSIM_VIEWER_DIR, install Chromium (apt-get install chromium fonts-dejavu-core) and"
  echo "  Node.js, then run tests/viewer/$test_name (CI=true makes a missing piece a failure)."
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
bin="${IMSIM_BIN:-${CARGO_TARGET_DIR:-$repo/target}/debug/imsim}"
if [ ! -x "$bin" ]; then
  (cd "$repo" && cargo build --quiet)
fi
