"""The GIL is released while replications run: a second Python thread
keeps counting during the call."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import imsim


def count_while(busy: threading.Event) -> list[int]:
    n = [0]

    def counter() -> None:
        while busy.is_set():
            n[0] += 1

    thread = threading.Thread(target=counter)
    thread.start()
    return n, thread


def test_a_second_thread_runs_during_a_call(tmp_path: Path):
    busy = threading.Event()
    busy.set()
    n, thread = count_while(busy)
    time.sleep(0.5)
    idle = n[0] / 0.5
    start, before = time.monotonic(), n[0]
    imsim.run("tp", replications=2, trials=150_000, threads=1, out=tmp_path / "r")
    during = (n[0] - before) / (time.monotonic() - start)
    busy.clear()
    thread.join()
    # A call holding the GIL lets the thread count ~0.4% of its idle rate
    # (docs/python.md); released, it keeps most of it (2 cores, 1 worker).
    assert during > 0.1 * idle, (during, idle)
