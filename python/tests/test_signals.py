"""Ctrl-C and kill: a real SIGINT during a call checkpoints every group and
raises imsim.Interrupted (a KeyboardInterrupt) with the CLI's message; a
second Ctrl-C is an ordinary KeyboardInterrupt and the process lives on;
`imsim.resume` (in the same process or another) finishes the job with the
bytes of an uninterrupted run. So does a process killed outright, from its
periodic checkpoints."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import imsim

from conftest import assert_same_files, python_script

JOB = dict(replications=8, trials=300_000, seed=4, threads=2, checkpoint_every=5_000)

INTERRUPTED = """
import imsim, os, signal, sys, threading, time
# A process started with SIGINT ignored (no job control) gets Python's handler back.
signal.signal(signal.SIGINT, signal.default_int_handler)
kill = lambda: os.kill(os.getpid(), signal.SIGINT)
threading.Timer(float(sys.argv[2]), kill).start()
try:
    imsim.run("tp", out=sys.argv[1], **JOB)
    print("finished", flush=True)
except imsim.Interrupted as e:
    assert isinstance(e, KeyboardInterrupt) and e.exit_code == 130
    print("interrupted:", e, flush=True)
threading.Timer(0.2, kill).start()
try:
    time.sleep(10)
except KeyboardInterrupt as e:
    print("second:", type(e).__name__, flush=True)
imsim.resume(sys.argv[1])
print("resumed", flush=True)
"""


def reference(tmp_path: Path) -> Path:
    return imsim.run("tp", out=tmp_path / "reference", **JOB).out


def test_ctrl_c_checkpoints_raises_once_and_resumes_bit_identically(tmp_path: Path):
    out = tmp_path / "interrupted"
    code = f"JOB = {JOB!r}\n" + INTERRUPTED
    done = subprocess.run(python_script(code) + [str(out), "1.0"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    said = ("interrupted:", "second:", "resumed")
    lines = [line for line in done.stdout.splitlines() if line.startswith(said)]
    assert lines[0].startswith("interrupted: interrupted by SIGINT: every group's state is saved in "), lines
    assert f"continue with `imsim resume {out}`" in lines[0]
    assert lines[1:] == ["second: KeyboardInterrupt", "resumed"], lines
    assert not (out / "checkpoint").exists()
    assert_same_files(out, reference(tmp_path))


def test_a_killed_process_resumes_bit_identically_from_its_checkpoints(tmp_path: Path):
    out = tmp_path / "killed"
    code = f"import imsim, sys\nimsim.run('tp', out=sys.argv[1], **{JOB!r})"
    child = subprocess.Popen(python_script(code) + [str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    while not list((out / "checkpoint").glob("*.ckpt")) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)
    child.send_signal(signal.SIGKILL)
    child.wait()
    assert child.returncode == -signal.SIGKILL
    assert (out / "checkpoint").is_dir()
    imsim.resume(out)
    assert_same_files(out, reference(tmp_path))
