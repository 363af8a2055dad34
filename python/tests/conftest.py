"""Shared fixtures: the `imsim` binary the wheel is compared with, and
helpers that compare output directories byte for byte."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def cli() -> Path:
    """The CLI binary: $IMSIM_BIN, else the one `cargo test` built."""
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    for candidate in [os.environ.get("IMSIM_BIN"), target / "release" / "imsim", target / "debug" / "imsim"]:
        if candidate and Path(candidate).is_file():
            return Path(candidate)
    pytest.fail("no imsim binary: set IMSIM_BIN or run `cargo build` first")


def run_cli(cli: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    """Runs the binary; fails the test on a non-zero exit when `check`."""
    done = subprocess.run([str(cli), *args], capture_output=True, text=True)
    if check and done.returncode != 0:
        pytest.fail(f"imsim {' '.join(args)} exited {done.returncode}: {done.stderr}")
    return done


def files(dir: Path) -> dict[str, bytes]:
    """Every file under `dir` (but the lock, which holds a pid), by relative path."""
    return {
        str(p.relative_to(dir)): p.read_bytes()
        for p in sorted(dir.rglob("*"))
        if p.is_file() and p.name != "imsim.lock"
    }


def assert_same_files(a: Path, b: Path) -> int:
    """Asserts `a` and `b` hold the same files with the same bytes; returns how many."""
    fa, fb = files(a), files(b)
    assert sorted(fa) == sorted(fb), (sorted(set(fa) ^ set(fb)))
    differing = [name for name in fa if fa[name] != fb[name]]
    assert not differing, f"files differing: {differing}"
    assert fa, "no files written"
    return len(fa)


def python_script(code: str) -> list[str]:
    """A command running `code` in this interpreter (the test venv)."""
    return [sys.executable, "-c", code]


__all__ = ["cli", "run_cli", "files", "assert_same_files", "python_script", "REPO", "shutil"]
