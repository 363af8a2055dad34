#!/usr/bin/env bash
# The Python package's CI step (issue 36): the wheel built by a pinned
# maturin (build-requirements.txt) with `maturin build --release`, installed
# into a fresh virtual environment with the pinned test packages
# (tests/requirements.txt); then the pytest suite (API, errors, Ctrl-C and
# resume, the GIL, bit-identity with the `imsim` binary `cargo test` built),
# the quickstart script, and the quickstart notebook executed by nbclient.
#
#   python/ci.sh        # after `cargo test --workspace`
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/.." && pwd)"
target="${CARGO_TARGET_DIR:-$repo/target}"
export CARGO_TARGET_DIR="$target"
out="$target/python-test"
rm -rf "$out"
mkdir -p "$out"

# The binary the wheel's files are compared with.
bin="${IMSIM_BIN:-$target/debug/imsim}"
if [ ! -x "$bin" ]; then
  (cd "$repo" && cargo build --quiet --bin imsim)
fi

# maturin, pinned, in a virtual environment of its own (kept between runs).
build="$target/python-build-venv"
[ -x "$build/bin/maturin" ] || python3 -m venv "$build"
"$build/bin/pip" install --quiet --disable-pip-version-check -r "$here/build-requirements.txt"
start=$(date +%s)
"$build/bin/maturin" build --release --quiet -m "$here/Cargo.toml" --out "$out/wheels" -i python3
echo "python: wheel built in $(( $(date +%s) - start )) s: $(ls "$out"/wheels)"

# A fresh environment: the pinned test packages, then the wheel.
venv="$out/venv"
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check -r "$here/tests/requirements.txt"
"$venv/bin/pip" install --quiet --disable-pip-version-check --no-index "$out"/wheels/*.whl

cd "$out"
IMSIM_BIN="$bin" "$venv/bin/python" -m pytest -q -p no:cacheprovider "$here/tests"
IMSIM_QUICKSTART_OUT="$out/quickstart-script" "$venv/bin/python" "$repo/examples/python/quickstart.py" > "$out/quickstart.txt"
"$venv/bin/python" - "$repo/examples/python/quickstart.ipynb" "$out" <<'PY'
import sys
import nbformat
from nbclient import NotebookClient
path, out = sys.argv[1], sys.argv[2]
nb = nbformat.read(path, as_version=4)
assert all(not c.get("outputs") and c.get("execution_count") is None
           for c in nb.cells if c.cell_type == "code"), f"{path}: outputs not stripped"
NotebookClient(nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": out}}).execute()
nbformat.write(nb, f"{out}/quickstart.ipynb")
# The progress bar reaches the cells (the kernel's stderr is no terminal).
bars = [o["text"] for c in nb.cells if c.cell_type == "code" for o in c.outputs
        if o.get("name") == "stderr" and "trials/s" in o.get("text", "")]
assert bars, "no progress bar in the notebook's outputs"
print(f"notebook: {sum(c.cell_type == 'code' for c in nb.cells)} cells executed ({out}/quickstart.ipynb)")
PY
echo "python package: passed (wheel, venv, notebook and their outputs in $out)"
