#!/usr/bin/env python3
"""Learning curves from imsim's evaluations table (issue 24).

    python curves.py DIR [--out curves.png]

DIR is the output directory of `imsim experiment` (or `imsim merge`, or
`imsim run`). Reads DIR/evaluations.parquet and draws, per condition, the
mean performance of the learnable tasks against training trials: one line
per η_p (and variant), the mean over replications with a 95% band (mean ±
1.96 standard errors). Then it checks that the table and the summaries tell
one story: each replication's final-evaluation mean equals its
`final_learnable_mean` in replications.csv, and each cell's mean of those
equals cells.csv's `final_learnable_mean`, exactly (the same f64, not
"close"). It exits non-zero when one does not.

Exactness: imsim sums left to right from 0.0 (a replication's learnable
tasks in task order, then a cell's replications by index) and divides by
the count. So does `ordered_sum` below; numpy's sum (pairwise) and Python's
built-in sum (compensated since 3.12) would not give the same last bit.
"""

import argparse
import csv
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import polars as pl  # noqa: E402

KEY = ["variant", "condition", "predictor_lr", "replication"]


def ordered_sum(xs):
    """Left to right from 0.0, as imsim sums."""
    total = 0.0
    for x in xs:
        total += x
    return total


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path)
    ap.add_argument("--out", type=Path, default=Path("curves.png"))
    args = ap.parse_args()

    table = pl.read_parquet(args.dir / "evaluations.parquet")
    # One row per (replication, evaluation): the mean of its learnable tasks.
    # The table is in the job's order, so the lists are in task order.
    per_eval = (
        table.filter(pl.col("task_class") != "impossible")
        .group_by(KEY + ["evaluation"], maintain_order=True)
        .agg(pl.col("trial").first(), pl.col("performance"))
    )
    per_eval = per_eval.with_columns(
        pl.col("performance")
        .map_elements(lambda p: ordered_sum(p) / len(p), return_dtype=pl.Float64)
        .alias("learnable")
    )

    # The figure: per condition, per (variant, η_p), mean ± 95% over replications.
    curves = (
        per_eval.group_by(["variant", "condition", "predictor_lr", "evaluation"], maintain_order=True)
        .agg(pl.col("trial").first(), pl.col("learnable").mean().alias("mean"),
             pl.col("learnable").std().alias("sd"), pl.len().alias("n"))
    )
    conditions = list(dict.fromkeys(curves["condition"].to_list()))
    cols = min(3, len(conditions))
    rows = math.ceil(len(conditions) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), sharex=True, sharey=True, squeeze=False)
    for ax, condition in zip(axes.flat, conditions):
        of = curves.filter(pl.col("condition") == condition)
        for (variant, lr), line in of.group_by(["variant", "predictor_lr"], maintain_order=True):
            trial = line["trial"].to_numpy()
            mean = line["mean"].to_numpy()
            half = 1.96 * line["sd"].fill_null(0.0).to_numpy() / line["n"].to_numpy() ** 0.5
            label = (f"{variant} " if variant else "") + (f"η_p={lr}" if condition != "random" else "")
            ax.plot(trial, mean, lw=1.2, label=label or None)
            ax.fill_between(trial, mean - half, mean + half, alpha=0.25, lw=0)
        ax.set_title(condition)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        if any(ax.get_legend_handles_labels()[1]):
            ax.legend(fontsize=8, loc="lower right")
    for ax in axes.flat[len(conditions):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("training trials")
    for ax in axes[:, 0]:
        ax.set_ylabel("learnable-task performance")
    fig.suptitle("mean over replications, 95% band", fontsize=10)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)

    # The final evaluation of each replication, in the table's order.
    final = per_eval.group_by(KEY, maintain_order=True).agg(pl.col("learnable").last())
    failures = []
    checked = {"replications": 0, "cells": 0}
    by_variant = {}
    for variant, condition, lr, rep, value in final.iter_rows():
        by_variant.setdefault(variant, []).append((condition, lr, rep, value))
    for variant, reps in by_variant.items():
        where = args.dir / variant if variant else args.dir
        # Per replication: replications.csv's final_learnable_mean.
        rows_csv = read_csv(where / "replications.csv")
        if len(rows_csv) != len(reps):
            failures.append(f"{where}/replications.csv has {len(rows_csv)} rows, the table {len(reps)} replications")
        for row, (condition, lr, rep, value) in zip(rows_csv, reps):
            want = float(row["final_learnable_mean"])
            same = (row["condition"], float(row["predictor_lr"]), int(row["replication"])) == (condition, lr, rep)
            if not same or value != want:
                failures.append(f"{variant or '-'} {condition} η_p={lr} #{rep}: table {value!r}, replications.csv {want!r}")
            checked["replications"] += 1
        # Per cell: cells.csv's final_learnable_mean (experiments only).
        if not (where / "cells.csv").exists():
            continue
        for cell in read_csv(where / "cells.csv"):
            lr = float(cell["predictor_lr"])
            of = [v for (c, l, _, v) in sorted((r for r in reps), key=lambda r: r[2]) if c == cell["condition"] and l == lr]
            got = ordered_sum(of) / len(of)
            want = float(cell["final_learnable_mean"])
            status = "==" if got == want else "!="
            print(f"{variant or '-':>8} {cell['condition']:>7} η_p={lr:<6} n={len(of):<3} "
                  f"final learnable mean {got!r} {status} cells.csv {want!r}")
            if got != want:
                failures.append(f"{variant or '-'} {cell['condition']} η_p={lr}: table {got!r}, cells.csv {want!r}")
            checked["cells"] += 1
    print(f"{table.height} rows; figure written to {args.out}")
    if failures:
        raise AssertionError(f"{len(failures)} mismatches, first: {failures[0]}")
    print(f"{checked['replications']} replications and {checked['cells']} cells: "
          "the table's final means equal replications.csv's and cells.csv's, bit for bit")


if __name__ == "__main__":
    sys.exit(main())
