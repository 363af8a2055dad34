"""The same bits as the CLI: every file `imsim.run` / `imsim.experiment`
writes equals the `imsim` binary's, byte for byte (replications.csv,
results.json, the MCAP logs, evaluations.parquet, the figures), at 1 and 2
threads; and the in-memory tables equal the files."""

from __future__ import annotations

from pathlib import Path

import imsim
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from conftest import assert_same_files, files, run_cli
from test_api import VARIANTS, assert_table_is_csv


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("condition", ["tp", "sap-td"])
def test_run_writes_the_clis_bytes(tmp_path: Path, cli: Path, condition: str, threads: int):
    args = dict(replications=3, trials=1500, seed=4, threads=threads, log="trials")
    r = imsim.run(condition, out=tmp_path / "py", **args)
    run_cli(cli, "run", "--condition", condition, "--replications", "3", "--trials", "1500", "--seed", "4",
            "--threads", str(threads), "--log", "trials", "--out", str(tmp_path / "cli"))
    n = assert_same_files(r.out, tmp_path / "cli")
    assert n >= 6
    assert_table_is_csv(r.replications, tmp_path / "cli" / "replications.csv")
    assert pa.table(r.evaluations).equals(pq.read_table(tmp_path / "cli" / "evaluations.parquet"))


@pytest.mark.parametrize("threads", [1, 2])
def test_an_experiment_with_variants_writes_the_clis_bytes(tmp_path: Path, cli: Path, threads: int):
    (tmp_path / "variants.toml").write_text(VARIANTS)
    r = imsim.experiment(tmp_path / "variants.toml", out=tmp_path / "py", threads=threads)
    run_cli(cli, "experiment", str(tmp_path / "variants.toml"), "--threads", str(threads),
            "--out", str(tmp_path / "cli"))
    n = assert_same_files(r.out, tmp_path / "cli")
    assert n > 10
    assert_table_is_csv(r.cells, tmp_path / "cli" / "variants.csv")
    for name in ["tau-a", "tau-b"]:
        assert_table_is_csv(r.replications, tmp_path / "cli" / name / "replications.csv", variant=name)
        assert_table_is_csv(r.cells.__class__(imsim._imsim.cells(str(r.out / name))),
                            tmp_path / "cli" / name / "cells.csv")
    assert pa.table(r.evaluations).equals(pq.read_table(tmp_path / "cli" / "evaluations.parquet"))


def test_a_dict_experiment_is_the_files_bar_its_recorded_source(tmp_path: Path, cli: Path):
    import json
    import tomllib

    r = imsim.experiment(tomllib.loads(VARIANTS), out=tmp_path / "py", threads=1)
    again = imsim.experiment(tomllib.loads(VARIANTS), out=tmp_path / "again", threads=2)
    assert_same_files(r.out, again.out)
    (tmp_path / "(dict).toml").write_text(VARIANTS)
    run_cli(cli, "experiment", str(tmp_path / "(dict).toml"), "--out", str(tmp_path / "cli"))
    ours, theirs = files(r.out), files(tmp_path / "cli")
    for name in ours:
        if name.endswith("experiment.json"):
            a, b = json.loads(ours[name]), json.loads(theirs[name])
            assert a.pop("source") == "(dict)" and b.pop("source") == "(dict).toml"  # the file name only
            assert a == b
        else:
            assert ours[name] == theirs[name], name
    assert sorted(ours) == sorted(theirs)


def test_shards_merge_as_on_the_cli(tmp_path: Path, cli: Path):
    (tmp_path / "v.toml").write_text(VARIANTS)
    shards = [imsim.experiment(tmp_path / "v.toml", shard=f"{k}/2", out=tmp_path / f"s{k}").out for k in (1, 2)]
    again = imsim.experiment(tmp_path / "v.toml", shard="1/2", out=tmp_path / "s1")  # idempotent
    assert again.out == shards[0]
    merged = imsim.merge(shards, tmp_path / "merged")
    run_cli(cli, "experiment", str(tmp_path / "v.toml"), "--out", str(tmp_path / "cli"))
    assert_same_files(merged.out, tmp_path / "cli")
