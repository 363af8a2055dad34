"""Progress: a callable gets the job's status (the library's progress
feed); `progress=False` is silent; `True` outside Jupyter is the CLI's
(lines on a stderr that is no terminal)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import imsim

from conftest import python_script


def test_a_callback_gets_the_status_up_to_the_end(tmp_path: Path):
    seen: list[dict] = []
    imsim.run("tp", replications=4, trials=40_000, threads=1, out=tmp_path / "r", progress=seen.append)
    assert seen, "no status"
    last = seen[-1]
    assert last["finished"] and last["label"] == "tp"
    assert (last["trials"], last["total_trials"], last["replications"]) == (160_000, 160_000, 4)
    trials = [s["trials"] for s in seen]
    assert trials == sorted(trials)
    assert "trials/s" in last["text"]


def test_off_is_silent_and_on_is_the_clis_lines(tmp_path: Path):
    env = dict(os.environ, IMSIM_PROGRESS_EVERY="0.001")
    for flag, lines in [("False", False), ("True", True)]:
        code = f"import imsim, sys\nimsim.run('tp', replications=2, trials=30_000, out=sys.argv[1], progress={flag})"
        done = subprocess.run(python_script(code) + [str(tmp_path / flag)], capture_output=True, text=True, env=env)
        assert done.returncode == 0, done.stderr
        assert ("imsim: tp: " in done.stderr) == lines, done.stderr
        if not lines:
            assert done.stderr == ""
