"""Errors: one hierarchy, each exception the CLI's exit class with the
CLI's one-line message; never a PanicException."""

from __future__ import annotations

import warnings
from pathlib import Path

import imsim
import pytest

from conftest import run_cli


def cli_message(cli: Path, *args: str) -> tuple[int, str]:
    done = run_cli(cli, *args, check=False)
    line = done.stderr.strip().splitlines()[-1]
    assert line.startswith("imsim: error: "), done.stderr
    return done.returncode, line.removeprefix("imsim: error: ")


def test_a_bad_key_is_an_input_error_with_the_clis_message(tmp_path: Path, cli: Path):
    with pytest.raises(imsim.InputError) as e:
        imsim.run("tp", replications=1, trials=10, set={"selector.taux": 1}, out=tmp_path / "py")
    code, message = cli_message(cli, "run", "--replications", "1", "--trials", "10", "--set", "selector.taux=1",
                                "--out", str(tmp_path / "cli"))
    assert (e.value.exit_code, str(e.value)) == (code, message) == (2, message)
    assert isinstance(e.value, imsim.Error) and isinstance(e.value, ValueError)


def test_a_bad_value_names_the_key(tmp_path: Path, cli: Path):
    with pytest.raises(imsim.InputError) as e:
        imsim.run("tp", replications=1, trials=10, set={"selector.tau": -1.0}, out=tmp_path / "py")
    code, message = cli_message(cli, "run", "--replications", "1", "--trials", "10", "--set", "selector.tau=-1.0",
                                "--out", str(tmp_path / "cli"))
    assert str(e.value) == message and "selector.tau" in message and e.value.exit_code == code


def test_an_unknown_condition_is_bad_input():
    with pytest.raises(imsim.InputError, match="invalid value 'tpx'"):
        imsim.run("tpx", replications=1, trials=10)


def test_a_directory_holding_results_is_refused_unless_force(tmp_path: Path):
    imsim.run("tp", replications=1, trials=50, out=tmp_path / "r")
    with pytest.raises(imsim.InputError, match="already holds the results .* pass --force"):
        imsim.run("tp", replications=1, trials=50, out=tmp_path / "r")
    imsim.run("tp", replications=1, trials=60, out=tmp_path / "r", force=True)


def test_an_unwritable_output_is_an_output_error(tmp_path: Path, cli: Path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(imsim.OutputError) as e:
        imsim.run("tp", replications=1, trials=10, out=tmp_path / "file" / "out")
    code, message = cli_message(cli, "run", "--replications", "1", "--trials", "10",
                                "--out", str(tmp_path / "file" / "out"))
    assert (str(e.value), e.value.exit_code) == (message, code)


def test_resume_without_checkpoints_and_a_bad_log_are_input_errors(tmp_path: Path):
    with pytest.raises(imsim.InputError):
        imsim.resume(tmp_path / "nothing")
    (tmp_path / "x.mcap").write_bytes(b"not a log")
    with pytest.raises(imsim.InputError, match="not an MCAP file"):
        imsim.read_log(tmp_path / "x.mcap")


def test_a_config_that_is_not_toml_is_an_input_error():
    with pytest.raises(imsim.InputError, match="invalid TOML"):
        imsim.run("tp", replications=1, trials=10, config="[selector\ntau = 1")


def test_the_classes_form_one_hierarchy():
    for cls in (imsim.InputError, imsim.OutputError, imsim.CheckError, imsim.Interrupted):
        assert issubclass(cls, imsim.Error)
    assert issubclass(imsim.Interrupted, KeyboardInterrupt)


def test_a_warning_is_a_python_warning_with_the_clis_line(tmp_path: Path, cli: Path, capfd: pytest.CaptureFixture[str]):
    # --force keeps what imsim does not write, and says so: the CLI on
    # stderr, the package through `warnings`, at the caller's line.
    for out in (tmp_path / "py", tmp_path / "cli"):
        out.mkdir()
        (out / "notes.txt").write_text("mine")
    capfd.readouterr()
    with pytest.warns(imsim.ImsimWarning, match="--force left what imsim does not write") as caught:
        imsim.run("tp", replications=1, trials=50, out=tmp_path / "py", force=True)
    assert [w.filename for w in caught] == [__file__]
    assert capfd.readouterr().err == "", "nothing on stderr from the package"
    done = run_cli(cli, "run", "--replications", "1", "--trials", "50", "--out", str(tmp_path / "cli"), "--force")
    line = next(l for l in done.stderr.splitlines() if "warning" in l)
    assert line == "imsim: warning: " + str(caught[0].message).replace(str(tmp_path / "py"), str(tmp_path / "cli"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", imsim.ImsimWarning)
        with pytest.raises(imsim.ImsimWarning):
            imsim.run("tp", replications=1, trials=50, out=tmp_path / "py", force=True)
