#!/usr/bin/env python3
"""Old against new results of one experiment, replication by replication.

    python3 compare.py OLD/replications.csv NEW/replications.csv [--markdown]

Both files come from the same experiment file and master seed, run by two
imsim versions whose training is the same but whose evaluations draw
differently (issue 22: keyed evaluation streams). The replications are then
pairs: the same seed and the same training trajectory (the `moves` column
must agree, and the script fails when it does not), measured by two
independent sets of evaluation trials. Per cell it prints the reach share
old and new with McNemar's exact test on the discordant pairs, the mean
trials to criterion old and new (reached only), the mean paired difference
over the replications that reached in both with a 95% percentile bootstrap
interval (10,000 resamples, seeded: the output is the same on every run),
and the final learnable performance old and new. Standard library only.
"""

import csv
import math
import random
import sys
from collections import OrderedDict


def read(path):
    cells = OrderedDict()
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            key = (row["condition"], row["predictor_lr"], row.get("variant", ""))
            cells.setdefault(key, {})[int(row["replication"])] = row
    return cells


def ttc(row):
    return int(row["trials_to_criterion"]) if row["trials_to_criterion"] else None


def mcnemar(b, c):
    """Two-sided exact McNemar p-value for b and c discordant pairs."""
    n = b + c
    if n == 0:
        return 1.0
    k = min(b, c)
    p = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return min(1.0, 2 * p)


def bootstrap(diffs, rng, resamples=10_000):
    if not diffs:
        return None
    means = []
    for _ in range(resamples):
        sample = [diffs[rng.randrange(len(diffs))] for _ in diffs]
        means.append(sum(sample) / len(sample))
    means.sort()
    return means[int(0.025 * resamples)], means[int(0.975 * resamples) - 1]


def mean(xs):
    return sum(xs) / len(xs) if xs else None


def fmt(x, digits=0):
    if x is None:
        return "—"
    return f"{x:,.{digits}f}"


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    old, new = read(argv[1]), read(argv[2])
    markdown = "--markdown" in argv
    if list(old) != list(new):
        sys.exit("compare.py: the two files hold different cells")
    rng = random.Random(22)
    rows, worst = [], 1.0
    for key in old:
        o, n = old[key], new[key]
        if sorted(o) != sorted(n):
            sys.exit(f"compare.py: cell {key} has different replications")
        for r in o:
            if o[r]["seed"] != n[r]["seed"] or o[r]["moves"] != n[r]["moves"]:
                sys.exit(f"compare.py: cell {key} replication {r}: another seed or another training (moves)")
        reps = sorted(o)
        ro = [ttc(o[r]) is not None for r in reps]
        rn = [ttc(n[r]) is not None for r in reps]
        b = sum(1 for x, y in zip(ro, rn) if x and not y)
        c = sum(1 for x, y in zip(ro, rn) if y and not x)
        p = mcnemar(b, c)
        worst = min(worst, p)
        to = [ttc(o[r]) for r in reps if ttc(o[r]) is not None]
        tn = [ttc(n[r]) for r in reps if ttc(n[r]) is not None]
        both = [ttc(n[r]) - ttc(o[r]) for r in reps if ttc(o[r]) is not None and ttc(n[r]) is not None]
        ci = bootstrap(both, rng)
        fo = mean([float(o[r]["final_learnable_mean"]) for r in reps])
        fn = mean([float(n[r]["final_learnable_mean"]) for r in reps])
        rows.append(
            [
                key[0] if not key[2] else f"{key[2]}: {key[0]}",
                key[1] or "—",
                f"{sum(ro)}/{len(reps)} → {sum(rn)}/{len(reps)}",
                f"{p:.2f}",
                f"{fmt(mean(to))} → {fmt(mean(tn))}",
                (
                    f"{fmt(mean(both))} [{fmt(ci[0])}, {fmt(ci[1])}]"
                    if ci
                    else "—"
                ),
                f"{fo:.3f} → {fn:.3f}",
            ]
        )
    head = ["condition", "η_p", "reached old → new", "McNemar p", "mean trials to 95% old → new",
            "paired Δ trials [95% CI]", "final learnable perf old → new"]
    if markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for r in rows:
            print("| " + " | ".join(r) + " |")
    else:
        for r in [head] + rows:
            print("\t".join(r))
    print(f"\nsmallest McNemar p over {len(rows)} cells: {worst:.2f}")


if __name__ == "__main__":
    main(sys.argv)
