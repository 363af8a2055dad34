#!/usr/bin/env bash
# The analysis example's CI step (issue 24): a virtual environment from
# PyPI with the pinned versions of requirements.txt, a fresh small
# experiment (small.toml) run by the binary `cargo test --workspace` built,
# then curves.py on it, which fails on a final mean that differs from
# cells.csv's or replications.csv's. Outputs in the folder it prints.
#
#   examples/analysis/ci.sh        # after `cargo test --workspace`
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
target="${CARGO_TARGET_DIR:-$repo/target}"
out="$target/analysis-test"

# The binary `cargo test --workspace` built, or a fresh build of it.
bin="${IMSIM_BIN:-$target/debug/imsim}"
if [ ! -x "$bin" ]; then
  (cd "$repo" && cargo build --quiet)
fi

venv="$target/analysis-venv"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check -r "$here/requirements.txt"

rm -rf "$out"
mkdir -p "$out"
"$bin" experiment "$here/small.toml" --out "$out/experiment" > "$out/experiment.txt"
"$venv/bin/python" "$here/curves.py" "$out/experiment" --out "$out/curves.png"
# The findings tables of RESULTS.md and docs/sensitivity.md (findings.py,
# standard library only) on the same experiment: one row, whose `tp` cell
# must say what cells.csv says.
python3 "$here/findings.py" conditions "$out/experiment" > "$out/findings.md"
python3 - "$out" <<'PY'
import csv, sys
out = sys.argv[1]
rows = [l for l in open(f"{out}/findings.md") if l.startswith("| experiment |")]
assert len(rows) == 1, rows
tp = next(r for r in csv.DictReader(open(f"{out}/experiment/cells.csv")) if r["condition"] == "tp")
cell = rows[0].split(" | ")[5]
assert cell.startswith(f"{tp['reached']}/{tp['n']}, "), (cell, tp)
PY
echo "analysis example: passed (figure, findings, experiment and its output in $out)"
