"""The API: versions, conditions, configurations in their three forms, the
result object and its tables."""

from __future__ import annotations

import csv
import math
import tomllib
from pathlib import Path

import imsim
import pyarrow as pa
import pytest

from conftest import REPO, assert_same_files, run_cli


def test_version_is_the_crates():
    cargo = tomllib.loads((REPO / "Cargo.toml").read_text())
    assert imsim.__version__ == cargo["workspace"]["package"]["version"]


def test_conditions_are_the_clis():
    assert sorted(imsim.conditions()) == sorted(["tp", "tp-pi", "sp", "sap", "sp-td", "sap-td", "random"])


def test_default_config_is_the_embedded_toml():
    embedded = tomllib.loads((REPO / "systems" / "default.toml").read_text())
    assert imsim.default_config() == embedded


def test_a_changed_default_config_gives_the_run_its_toml_gives(tmp_path: Path, cli: Path):
    config = imsim.default_config()
    config["selector"]["tau"] = 0.03
    config["predictor"]["lr"] = 0.07
    r = imsim.run("sap", replications=2, trials=600, seed=3, config=config, out=tmp_path / "dict", threads=1)
    text = "[selector]\ntau = 0.03\n[predictor]\nlr = 0.07\n"
    (tmp_path / "c.toml").write_text(text)
    imsim.run("sap", replications=2, trials=600, seed=3, config=text, out=tmp_path / "text", threads=1)
    imsim.run("sap", replications=2, trials=600, seed=3, config=tmp_path / "c.toml", out=tmp_path / "path")
    run_cli(cli, "run", "--condition", "sap", "--replications", "2", "--trials", "600", "--seed", "3",
            "--config", str(tmp_path / "c.toml"), "--out", str(tmp_path / "cli"))
    for other in ["text", "path", "cli"]:
        assert_same_files(r.out, tmp_path / other)


def test_set_takes_the_clis_keys(tmp_path: Path, cli: Path):
    r = imsim.run("tp", replications=2, trials=500, set={"selector.tau": 0.02}, out=tmp_path / "py")
    run_cli(cli, "run", "--replications", "2", "--trials", "500", "--set", "selector.tau=0.02",
            "--out", str(tmp_path / "cli"))
    assert_same_files(r.out, tmp_path / "cli")


def test_out_none_is_a_temporary_directory_the_result_owns():
    r = imsim.run("tp", replications=2, trials=300)
    out = r.out
    assert (out / "replications.csv").is_file()
    assert r.replications.num_rows == 2
    del r
    import gc

    gc.collect()
    assert not out.exists()


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _value(text: str):
    if text == "":
        return None
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def assert_table_is_csv(table: imsim.Table, path: Path, variant: str | None = None):
    """Every value of the table equals the CSV's, to the last bit."""
    rows = pa.table(table).to_pylist()
    expected = _csv_rows(path)
    if variant is not None:
        rows = [r for r in rows if r["variant"] == variant]
    assert len(rows) == len(expected) > 0
    for got, want in zip(rows, expected):
        for key, text in want.items():
            value, expected_value = got[key], _value(text)
            if isinstance(value, float) and isinstance(expected_value, (int, float)):
                assert value.hex() == float(expected_value).hex() or (math.isnan(value) and text == "NaN"), key
            else:
                assert value == expected_value, (key, value, text)


def test_the_tables_are_the_files(tmp_path: Path):
    r = imsim.run("sap-td", replications=3, trials=800, seed=5, out=tmp_path / "run")
    assert_table_is_csv(r.replications, r.out / "replications.csv")
    # A run writes no cells file: its .cells is its one cell, as the cells.csv
    # of an experiment of that one cell with the run's seed has it.
    one = f"seed = 5\npredictor_lrs = [0.05]\n[[cells]]\ncondition = \"sap-td\"\nreplications = 3\ntrials = 800\n"
    e = imsim.experiment(one, out=tmp_path / "one-cell")
    assert not (r.out / "cells.csv").exists() and r.cells is not None
    assert_table_is_csv(r.cells, e.out / "cells.csv")
    assert_table_is_csv(e.replications, r.out / "replications.csv")
    import pyarrow.parquet as pq

    assert pa.table(r.evaluations).equals(pq.read_table(r.out / "evaluations.parquet"))
    df = r.evaluations.to_pandas()
    assert len(df) == r.evaluations.num_rows == pq.read_metadata(r.out / "evaluations.parquet").num_rows
    pl = r.replications.to_polars()
    assert pl.height == 3 and pl["condition"].to_list() == ["sap-td"] * 3


def test_experiment_with_variants_tables(tmp_path: Path):
    r = imsim.experiment(VARIANTS, out=tmp_path / "e", threads=2)
    assert_table_is_csv(r.cells, r.out / "variants.csv")
    for name in ["tau-a", "tau-b"]:
        assert_table_is_csv(r.replications, r.out / name / "replications.csv", variant=name)
    import pyarrow.parquet as pq

    assert pa.table(r.evaluations).equals(pq.read_table(r.out / "evaluations.parquet"))


def test_duckdb_and_polars_take_the_tables_directly(tmp_path: Path):
    import duckdb
    import polars

    r = imsim.run("tp", replications=2, trials=400, out=tmp_path / "r")
    evaluations = r.evaluations
    n = duckdb.sql("select count(*) from evaluations").fetchall()[0][0]
    assert n == evaluations.num_rows
    assert polars.DataFrame(evaluations).height == n


def test_read_log_reads_one_channel_or_all(tmp_path: Path):
    r = imsim.run("tp", replications=1, trials=500, log="trials", out=tmp_path / "r")
    log = next((r.out / "logs").rglob("*.mcap"))
    evals = pa.table(imsim.read_log(log, "/eval"))
    ours = pa.table(r.evaluations)
    assert evals.num_rows == len(set(ours.column("evaluation").to_pylist()))
    assert "trial" in evals.column_names
    assert evals.column("trial").to_pylist() == sorted(set(ours.column("trial").to_pylist()))
    trials = pa.table(imsim.read_log(log, "/trial"))
    assert trials.num_rows == 500
    everything = pa.table(imsim.read_log(log))
    assert set(everything.column("topic").to_pylist()) >= {"/eval", "/trial"}
    with pytest.raises(imsim.InputError, match="no channel /nope"):
        imsim.read_log(log, "/nope")


VARIANTS = """
seed = 7
predictor_lrs = [0.05]
[[cells]]
condition = "tp"
replications = 2
trials = 700
[[cells]]
condition = "sap-td"
replications = 2
trials = 700
[[variants]]
name = "tau-a"
params = { selector = { tau = 0.02 } }
[[variants]]
name = "tau-b"
params = { selector = { tau = 0.05 } }
"""


def test_the_notebook_holds_the_scripts_cells():
    import json
    import re

    script = (REPO / "examples" / "python" / "quickstart.py").read_text()
    code = [b.partition("\n")[2].strip("\n") for b in re.split(r"^# %%", script, flags=re.M)[1:]
            if not b.startswith(" [markdown]")]
    nb = json.loads((REPO / "examples" / "python" / "quickstart.ipynb").read_text())
    cells = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert ["".join(c["source"]) for c in cells] == code
    assert all(c["outputs"] == [] and c["execution_count"] is None for c in cells), "outputs not stripped"
