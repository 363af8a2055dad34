#!/usr/bin/env python3
"""Prints the findings tables of docs/sensitivity.md and RESULTS.md from an experiment's output.

    python3 examples/analysis/findings.py conditions DIR [NAME=DIR ...]   # one η_p, six conditions: a row per variant
    python3 examples/analysis/findings.py sigma DIR [NAME=DIR ...]        # five η_p: a row per variant (σ sweep)
    python3 examples/analysis/findings.py cells DIR [NAME=DIR ...]        # reached and final learnable performance [CI] per cell
    python3 examples/analysis/findings.py grid DIR [NAME=DIR ...]         # the same as a table: a row per variant and condition, a column per η_p

DIR is what `imsim experiment` wrote: a directory with `variants.csv` and one
sub-directory per variant, or one without variants. NAME=DIR adds a finished
experiment without variants (e.g. the paper run) as the variant NAME, first
(or in its order in a σ sweep). With `--conditions a,b` before DIR, `cells`
and `grid` show only those conditions. Only the standard library is used; every number is
read from `replications.csv` and `cells.csv`, and the findings follow
RESULTS.md §1: (a) `sap` and `sp` never reach 95% and `sp` ends above `sap`;
(b) `sp-td` is the slowest of `sap-td`, `sp-td`, `tp`; (c) `sap-td`'s reached
count varies with η_p (by 5 or more of 20); (d) `tp` reaches 95% in every
replication with a mean under 150,000 trials; "`tp` first": `tp` is faster than
every other condition. A condition is slower than another when its mean trials
to criterion, counting a replication that never got there as the run length,
is higher; ties are broken by the lower mean final learnable performance.
"""

import csv
import pathlib
import re
import sys

TD = ("sap-td", "sp-td")


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def variants(args):
    """(name, directory) pairs in sweep order: DIR's variants plus every NAME=DIR."""
    root = pathlib.Path(args[0])
    found = []
    if (root / "variants.csv").exists():
        names = []
        for row in read_csv(root / "variants.csv"):
            if row["variant"] not in names:
                names.append(row["variant"])
        found = [(n, root / n) for n in names]
    else:
        found = [(root.name, root)]
    extras = []
    for extra in args[1:]:
        name, _, path = extra.partition("=")
        extras.append((name, pathlib.Path(path)))
    return sorted(extras + found, key=lambda v: sort_key(v[0]))


def sort_key(name):
    """Numeric order for σ sweeps (sigma-5 < sigma-10), else file order."""
    m = re.fullmatch(r"sigma-([0-9.]+)", name)
    return (0, float(m.group(1))) if m else (1, 0)


class Cell:
    """One (condition, η_p) cell of one variant: its replications' facts."""

    def __init__(self, rows):
        self.n = len(rows)
        reached = [int(r["trials_to_criterion"]) for r in rows if r["trials_to_criterion"]]
        self.reached = len(reached)
        self.finals = [float(r["final_learnable_mean"]) for r in rows]
        self.faults = sum(1 for r in rows if r["fault"])
        self._reached_ttc = reached

    def ttc(self, trials):
        """Mean trials to criterion, a replication that never got there counted as `trials`."""
        total = sum(self._reached_ttc) + (self.n - self.reached) * trials
        return total / self.n

    def final(self):
        return sum(self.finals) / self.n


def load(directory):
    """{(condition, η_p): Cell} and the run length of one experiment directory."""
    rows = read_csv(directory / "replications.csv")
    trials = int(read_csv(directory / "cells.csv")[0]["trials"])
    cells = {}
    for r in rows:
        cells.setdefault((r["condition"], r["predictor_lr"]), []).append(r)
    return {k: Cell(v) for k, v in cells.items()}, trials


def lrs(cells):
    return sorted({lr for (c, lr) in cells if c not in ("random",)}, key=float)


def slowest(cells, names, lr, trials):
    return max(names, key=lambda c: (cells[(c, lr)].ttc(trials), -cells[(c, lr)].final()))


def kilo(x):
    return f"{round(x / 1000)}k"


def conditions(args):
    order = variants(args)
    print("| variant | `sap` | `sp` | `sap-td` | `sp-td` | `tp` | `random` | (a) | (b) | (d) | `tp` first |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, directory in order:
        cells, trials = load(directory)
        (lr,) = lrs(cells)
        at = {c: cells[(c, "0" if c == "random" else lr)] for c in ("sap", "sp", "sap-td", "sp-td", "tp", "random")}
        out = []
        for c in ("sap", "sp", "sap-td", "sp-td", "tp", "random"):
            x = at[c]
            s = f"{x.reached}/{x.n}, {kilo(x.ttc(trials))}, {x.final():.2f}"
            if x.faults:
                s += f", {x.faults} diverged"
            out.append(s)
        if at["sap"].reached or at["sp"].reached:
            a = "no (reached)"
        else:
            a = "holds" if at["sp"].final() > at["sap"].final() else "half (sap ≥ sp)"
        slow = max(TD + ("tp",), key=lambda c: (at[c].ttc(trials), -at[c].final()))
        b = "holds" if slow == "sp-td" else f"no ({slow})"
        d = "holds" if at["tp"].reached == at["tp"].n and at["tp"].ttc(trials) < 150000 else "no"
        fast = min(at, key=lambda c: (at[c].ttc(trials), -at[c].final()))
        first = "holds" if fast == "tp" else f"no ({fast} first)"
        print(f"| {name} | " + " | ".join(out) + f" | {a} | {b} | {d} | {first} |")


def sigma(args):
    order = variants(args)
    print(
        "| σ | `sap` final | `sp` final | `sap-td` reached per η_p | `sp-td` reached per η_p "
        "| `tp` reached per η_p | `tp` mean trials (k) per η_p | `random` | (a) | (b) | (c) | (d) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, directory in order:
        cells, trials = load(directory)
        ls = lrs(cells)
        label = name.replace("sigma-", "") + "°"
        faults = sum(cells[(c, lr)].faults for c in TD for lr in ls)
        if faults:
            label += f" ({faults} TD replications diverged)"

        def finals(c):
            v = [cells[(c, lr)].final() for lr in ls]
            return f"{min(v):.2f}–{max(v):.2f}"

        def reached(c):
            return "/".join(str(cells[(c, lr)].reached) for lr in ls)

        tp_k = "/".join(str(round(cells[("tp", lr)].ttc(trials) / 1000)) for lr in ls)
        rnd = cells[("random", "0")]
        random = f"{rnd.reached}/{rnd.n}, {kilo(rnd.ttc(trials))}"
        if any(cells[(c, lr)].reached for c in ("sap", "sp") for lr in ls):
            a = "no (reached)"
        else:
            k = sum(cells[("sp", lr)].final() > cells[("sap", lr)].final() for lr in ls)
            a = f"half (sp > sap at {k}/{len(ls)} η_p)"
        if not any(cells[(c, lr)].reached for c in TD for lr in ls):
            b = "n/a (neither TD predictor reaches)"
        else:
            k = sum(slowest(cells, TD + ("tp",), lr, trials) == "sp-td" for lr in ls)
            b = f"{k}/{len(ls)} η_p"
        r = [cells[("sap-td", lr)].reached for lr in ls]
        if not any(r):
            c = "n/a (never reaches)"
        else:
            c = ("yes" if max(r) - min(r) >= 5 else "no") + f" (reached {reached('sap-td')})"
        k = sum(
            cells[("tp", lr)].reached == cells[("tp", lr)].n and cells[("tp", lr)].ttc(trials) < 150000 for lr in ls
        )
        d = f"{k}/{len(ls)} η_p"
        print(
            f"| {label} | {finals('sap')} | {finals('sp')} | {reached('sap-td')} | {reached('sp-td')} "
            f"| {reached('tp')} | {tp_k} | {random} | {a} | {b} | {c} | {d} |"
        )


def cells_table(args):
    keep, args = only(args)
    order = variants(args)
    for name, directory in order:
        rows = read_csv(directory / "cells.csv")
        print(f"{name}:")
        for r in rows:
            if keep is not None and r["condition"] not in keep:
                continue
            ttc = ""
            if r["ttc_mean_reached"]:
                ttc = f", TTC {kilo(float(r['ttc_mean_reached']))} [{kilo(float(r['ttc_ci_low']))}, {kilo(float(r['ttc_ci_high']))}]"
            print(
                f"  {r['condition']:>7} {r['predictor_lr']:>6}: {r['reached']}/{r['n']}, final "
                f"{float(r['final_learnable_mean']):.3f} [{float(r['final_learnable_ci_low']):.3f}, "
                f"{float(r['final_learnable_ci_high']):.3f}]{ttc}"
            )


def only(args):
    """The `--conditions a,b` filter (None: all) and the remaining arguments."""
    if args[:1] == ["--conditions"]:
        return args[1].split(","), args[2:]
    return None, args


def grid(args):
    keep, args = only(args)
    order = variants(args)
    tables = [(name, read_csv(directory / "cells.csv")) for name, directory in order]
    lr_list = sorted({r["predictor_lr"] for _, rows in tables for r in rows if r["condition"] != "random"}, key=float)
    print("| reading | condition | " + " | ".join(f"η_p = {lr}" for lr in lr_list) + " |")
    print("|---|---|" + "---:|" * len(lr_list))
    for name, rows in tables:
        conditions = []
        for r in rows:
            if r["condition"] not in conditions and (keep is None or r["condition"] in keep):
                conditions.append(r["condition"])
        for c in conditions:
            by_lr = {r["predictor_lr"]: r for r in rows if r["condition"] == c}
            out = []
            for lr in lr_list:
                r = by_lr.get(lr)
                if r is None:
                    out.append("")
                    continue
                s = (
                    f"{float(r['final_learnable_mean']):.3f} [{float(r['final_learnable_ci_low']):.3f}, "
                    f"{float(r['final_learnable_ci_high']):.3f}]"
                )
                if int(r["reached"]):
                    s += f", {r['reached']}/{r['n']} in {kilo(float(r['ttc_mean_reached']))}"
                out.append(s)
            print(f"| {name} | `{c}` | " + " | ".join(out) + " |")


if __name__ == "__main__":
    commands = {"conditions": conditions, "sigma": sigma, "cells": cells_table, "grid": grid}
    if len(sys.argv) < 3 or sys.argv[1] not in commands:
        sys.exit("usage: findings.py conditions|sigma|cells|grid DIR [NAME=DIR ...]")
    commands[sys.argv[1]](sys.argv[2:])
