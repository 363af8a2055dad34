# %% [markdown]
# # imsim from Python: a quickstart
#
# A run as tables, the learning curves of Figures 4–5 drawn from its
# evaluations, a small sweep over a `set` key written as a Python loop, and
# an experiment's cells table checked against `cells.csv` to the last bit.
# The same cells as `quickstart.ipynb` (a test holds them equal). Outputs go
# under `$IMSIM_QUICKSTART_OUT` (default `quickstart-out/`).

# %%
import csv
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import polars as pl

import imsim

OUT = Path(os.environ.get("IMSIM_QUICKSTART_OUT", "quickstart-out"))
print("imsim", imsim.__version__, "conditions:", ", ".join(imsim.conditions()))

# %% [markdown]
# ## A run
# Eight replications of `sap-td` and of `tp`; `.replications`, `.cells` and
# `.evaluations` are Arrow tables (`.to_pandas()`, `.to_polars()`).

# %%
runs = {
    condition: imsim.run(condition, replications=8, trials=20_000, seed=1, out=OUT / condition, force=True)
    for condition in ["sap-td", "tp"]
}
replications = runs["sap-td"].replications.to_pandas()
replications[["replication", "seed", "trials_to_criterion", "final_learnable_mean"]]

# %% [markdown]
# ## Learning curves (Figures 4–5)
# Mean performance over the replications, per task, against training
# trials, from the evaluations table (one row per replication, evaluation
# and task).

# %%
fig, axes = plt.subplots(1, len(runs), figsize=(11, 4), sharey=True)
for ax, (condition, r) in zip(axes, runs.items()):
    ev = r.evaluations.to_polars()
    curves = ev.group_by(["task", "task_class", "trial"]).agg(pl.col("performance").mean()).sort(["task", "trial"])
    for (task, kind), curve in curves.group_by(["task", "task_class"], maintain_order=True):
        ax.plot(curve["trial"], curve["performance"], label=f"task {task} ({kind})")
    ax.set_title(condition)
    ax.set_xlabel("training trials")
axes[0].set_ylabel("performance (mean over replications)")
axes[-1].legend(fontsize=7)
fig.savefig(OUT / "curves.png", dpi=80)

# %% [markdown]
# ## A sweep over a `set` key
# Any configuration key the CLI's `--set` takes, as a plain loop.

# %%
sweep = {}
for tau in [0.01, 0.02, 0.05]:
    r = imsim.run("sap-td", replications=4, trials=10_000, set={"selector.tau": tau}, out=OUT / f"tau-{tau}", force=True)
    sweep[tau] = r.replications.to_pandas()["final_learnable_mean"].mean()
    print(f"selector.tau = {tau}: mean final learnable performance {sweep[tau]:.3f}")

# %% [markdown]
# ## An experiment, its cells checked against `cells.csv`
# Every value of the in-memory cells table equals the file's, bit for bit.

# %%
e = imsim.experiment(
    {"seed": 2, "trials": 5_000, "replications": 4, "predictor_lrs": [0.05],
     "cells": [{"condition": "sap-td"}, {"condition": "tp"}]},
    out=OUT / "experiment", force=True,
)
table = e.cells.to_pyarrow().to_pylist()
with open(e.out / "cells.csv", newline="") as f:
    rows = list(csv.DictReader(f))
assert len(table) == len(rows)
for got, want in zip(table, rows):
    for key, text in want.items():
        value = got[key]
        if isinstance(value, float):
            assert value.hex() == float(text).hex(), (key, value, text)
        else:
            assert str(value if value is not None else "") == text, (key, value, text)
print(f"cells table == cells.csv, {len(rows)} cells, to the last bit")
e.cells.to_pandas()
