#!/usr/bin/env python3
"""Prints the median throughput of every criterion result under target/criterion.

    python3 benches/medians.py [GROUP_PREFIX ...]

One line per benchmark: its id, the median time per iteration (ns or ms) and the median
throughput in millions of elements (arm moves) per second, from criterion's
`new/estimates.json` (median of the samples) and `new/benchmark.json`.
"""

import json
import pathlib
import sys

root = pathlib.Path(__file__).resolve().parent.parent / "target" / "criterion"
prefixes = sys.argv[1:]
for bench in sorted(root.glob("**/new/benchmark.json")):
    meta = json.loads(bench.read_text())
    name = meta["full_id"]
    if prefixes and not any(name.startswith(p) for p in prefixes):
        continue
    est = json.loads((bench.parent / "estimates.json").read_text())
    ns = est["median"]["point_estimate"]
    elements = (meta.get("throughput") or {}).get("Elements")
    rate = f"{elements / ns * 1e3:9.3f} M/s" if elements else ""
    time = f"{ns / 1e6:10.3f} ms" if ns >= 1e5 else f"{ns:10.1f} ns"
    print(f"{name:<40} {time} {rate}")
