"""imsim from Python: the simulator's jobs, results as Arrow tables.

A thin layer over the `imsim` Rust library: each call builds the command
line the `imsim` binary would get and runs it in this process, so the files
it writes, its errors and its resume are the CLI's, byte for byte. Every
default is the CLI's. See docs/python.md.

>>> import imsim
>>> r = imsim.run("tp", replications=4, trials=2000)     # doctest: +SKIP
>>> r.replications.to_pandas()                           # doctest: +SKIP
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence, Union

__all__ = [
    "__version__",
    "Error",
    "InputError",
    "OutputError",
    "CheckError",
    "Interrupted",
    "ImsimWarning",
    "Table",
    "Result",
    "run",
    "experiment",
    "resume",
    "merge",
    "default_config",
    "conditions",
    "read_log",
]


class Error(Exception):
    """An error of imsim: the CLI's one-line message, and `exit_code`, the
    status the `imsim` binary exits with for it."""

    exit_code: int = 1


class InputError(Error, ValueError):
    """Bad input (exit code 2): an argument, a configuration key, a file
    that cannot be read, an output directory refused (it holds results:
    pass `force=True`)."""

    exit_code = 2


class OutputError(Error, OSError):
    """A file or directory that could not be written (exit code 1); when
    replications had run, their work up to the last checkpoint is kept."""

    exit_code = 1


class CheckError(Error):
    """A check the command performs failed (exit code 1)."""

    exit_code = 1


class Interrupted(Error, KeyboardInterrupt):
    """The job was stopped (Ctrl-C, Jupyter's "interrupt kernel"): every
    group checkpointed; `imsim.resume(out)` finishes it bit-identically.
    A `KeyboardInterrupt` too (exit code 130)."""

    exit_code = 130


class ImsimWarning(UserWarning):
    """A warning of imsim (what the CLI prints as `imsim: warning: ...`):
    the job went on. Notes (what the CLI prints as `imsim: ...`) go to the
    `imsim` logger of `logging`, at INFO."""


def _warn(message: str) -> None:
    """Warns `message` (from the native module) as an `ImsimWarning`, at
    the first caller outside this package."""
    level, frame = 2, sys._getframe(1)
    while frame is not None and frame.f_globals.get("__name__", "").split(".")[0] == "imsim":
        level, frame = level + 1, frame.f_back
    warnings.warn(message, ImsimWarning, stacklevel=level)


from . import _imsim  # noqa: E402  (the exceptions above are what it raises)

__version__: str = _imsim.__version__

PathLike = Union[str, "os.PathLike[str]"]
Config = Union[Mapping[str, Any], PathLike]
Progress = Union[bool, Callable[[dict[str, Any]], Any]]


class _Bar:
    """A one-line text bar redrawn in place (`\\r`), for Jupyter, whose
    cells are no terminal: the library's status text after a 30-wide bar."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream

    def __call__(self, status: dict[str, Any]) -> None:
        share = status["trials"] / max(status["total_trials"], 1)
        bar = "#" * int(30 * share) + "." * (30 - int(30 * share))
        end = "\n" if status["finished"] else ""
        self.stream.write(f"\r{status['label']} [{bar}] {status['text']}{end}")
        self.stream.flush()


def _observer(progress: Progress) -> Optional[Callable[[dict[str, Any]], Any]]:
    """What `progress=` asks for: `False` nothing; a callable gets each
    status (a dict); `True` a bar in Jupyter, else the CLI's own (a bar on
    a terminal, a line every 30 s otherwise)."""
    if progress is False:
        return lambda status: None
    if callable(progress):
        return progress
    if "ipykernel" in sys.modules and not sys.stderr.isatty():
        return _Bar(sys.stderr)
    return None


class Table:
    """A table of results: Arrow data handed over without a copy through
    the Arrow PyCapsule interface (`__arrow_c_stream__`), which pandas
    (>= 2.2, with pyarrow), polars, DuckDB and pyarrow take directly."""

    def __init__(self, arrow: Any) -> None:
        self._arrow = arrow

    def __arrow_c_stream__(self, requested_schema: Any = None) -> Any:
        return self._arrow.__arrow_c_stream__(requested_schema)

    def __arrow_c_schema__(self) -> Any:
        return self._arrow.__arrow_c_schema__()

    @property
    def num_rows(self) -> int:
        """Rows."""
        return int(self._arrow.num_rows)

    @property
    def column_names(self) -> list[str]:
        """The columns, in order."""
        return [str(n) for n in self._arrow.column_names]

    def __len__(self) -> int:
        return self.num_rows

    def __repr__(self) -> str:
        return f"imsim.Table({self.num_rows} rows: {', '.join(self.column_names)})"

    def to_pyarrow(self) -> Any:
        """A `pyarrow.Table` (needs pyarrow)."""
        import pyarrow

        return pyarrow.table(self)

    def to_pandas(self) -> Any:
        """A `pandas.DataFrame` (needs pandas and pyarrow)."""
        return self.to_pyarrow().to_pandas()

    def to_polars(self) -> Any:
        """A `polars.DataFrame` (needs polars only)."""
        import polars

        return polars.DataFrame(self)


class Result:
    """A finished run or experiment: its output directory `out` and its
    tables, read from what the job wrote (each read once, when first asked
    for). With `out=None` the directory is a temporary one that this object
    owns: it is removed when the object goes."""

    def __init__(self, out: Path, owner: Optional[tempfile.TemporaryDirectory[str]] = None) -> None:
        self.out: Path = out
        self._owner = owner
        self._tables: dict[str, Optional[Table]] = {}

    def _table(self, name: str) -> Optional[Table]:
        if name not in self._tables:
            got = getattr(_imsim, name)(str(self.out))
            self._tables[name] = None if got is None else Table(got)
        return self._tables[name]

    @property
    def replications(self) -> Table:
        """`replications.csv`: one row per replication (an experiment with
        variants: every variant's, after a `variant` column)."""
        table = self._table("replications")
        assert table is not None
        return table

    @property
    def cells(self) -> Optional[Table]:
        """`cells.csv` (`variants.csv` with variants): one row per cell of
        an experiment. A run writes no cells file: its one cell, as the
        `cells.csv` of an experiment of that cell with the run's seed would
        hold it. `None` for one shard of a job (its cells are the merge's)."""
        return self._table("cells")

    @property
    def evaluations(self) -> Table:
        """The evaluations table: the rows of `evaluations.parquet`, one per
        replication, evaluation and task (docs/tables.md)."""
        table = self._table("evaluations")
        assert table is not None
        return table

    def __repr__(self) -> str:
        return f"imsim.Result(out={str(self.out)!r})"


def _out(out: Optional[PathLike]) -> tuple[Path, Optional[tempfile.TemporaryDirectory[str]]]:
    if out is not None:
        return Path(out), None
    owner = tempfile.TemporaryDirectory(prefix="imsim-")
    return Path(owner.name) / "out", owner


def _toml_file(value: Union[Mapping[str, Any], str], what: str, folder: str) -> str:
    """A TOML file holding `value` (a dict, or TOML text), in `folder`."""
    text = value if isinstance(value, str) else _imsim.toml_of_json(json.dumps(value), what)
    path = os.path.join(folder, f"{what}.toml")
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return path


def _is_path(value: Any) -> bool:
    if isinstance(value, os.PathLike):
        return True
    return isinstance(value, str) and "\n" not in value and value.strip().endswith(".toml")


def _sets(sets: Optional[Mapping[str, Any]]) -> list[str]:
    args: list[str] = []
    for key, value in (sets or {}).items():
        if isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, (int, float)):
            text = repr(value)
        elif isinstance(value, str):
            text = value
        else:
            text = _imsim.toml_of_json(json.dumps({"v": value}), "set").partition("=")[2].strip()
        args += ["--set", f"{key}={text}"]
    return args


def _opt(flag: str, value: Any) -> list[str]:
    return [] if value is None else [flag, str(value)]


def _call(argv: list[str], config: Optional[Union[Config, str]], what: str, progress: Progress) -> None:
    """Runs `imsim ARGV`, with `config` given as a file (`--config`, or the
    experiment file) when it is a dict or TOML text."""
    observer = _observer(progress)
    if config is None:
        _imsim.main(argv, observer)
        return
    if _is_path(config):
        given = os.fspath(config)  # type: ignore[arg-type]
        _imsim.main(argv + ([given] if what == "experiment" else ["--config", given]), observer)
        return
    with tempfile.TemporaryDirectory(prefix="imsim-config-") as folder:
        path = _toml_file(config, what, folder)  # type: ignore[arg-type]
        if what == "experiment":
            # Recorded (experiment.json) and named in errors as "(dict)" or
            # "(text)", not as the temporary file: the same dict, the same bytes.
            source = "(text)" if isinstance(config, str) else "(dict)"
            _imsim.main(argv + [path, "--source", source], observer)
        else:
            _imsim.main(argv + ["--config", path], observer)


def run(
    condition: str = "tp",
    *,
    replications: int = 20,
    trials: int = 400_000,
    seed: int = 1,
    predictor_lr: Optional[float] = None,
    config: Optional[Config] = None,
    set: Optional[Mapping[str, Any]] = None,
    threads: Optional[int] = None,
    out: Optional[PathLike] = None,
    force: bool = False,
    log: str = "summary",
    log_every: int = 1000,
    shard: Optional[str] = None,
    group_size: Optional[int] = None,
    checkpoint_every: Optional[int] = None,
    progress: Progress = True,
) -> Result:
    """`imsim run`: `replications` replications of `condition` (one of
    `conditions()`), `trials` training trials each.

    `config` is a dict (shaped like `default_config()`), a TOML file's path
    or TOML text; `set` maps `--set` keys to values (`{"selector.tau":
    0.02}`). `out=None` writes into a temporary directory the result owns.
    `predictor_lr=None` is the config's `predictor.lr`; `threads=None` all
    cores (results do not depend on it). `progress`: `True` a bar (the
    CLI's on a terminal, a text bar in Jupyter, the CLI's lines elsewhere),
    `False` none, or a callable given each status as a dict."""
    path, owner = _out(out)
    argv = ["run", "--condition", condition, "--replications", str(replications), "--trials", str(trials)]
    argv += ["--seed", str(seed), "--out", str(path), "--log", log, "--log-every", str(log_every)]
    argv += _opt("--predictor-lr", predictor_lr) + _opt("--threads", threads) + _opt("--shard", shard)
    argv += _opt("--group-size", group_size) + _opt("--checkpoint-every", checkpoint_every)
    argv += _sets(set) + (["--force"] if force else [])
    _call(argv, config, "config", progress)
    return Result(path, owner)


def experiment(
    file: Optional[Config] = None,
    *,
    out: Optional[PathLike] = None,
    force: bool = False,
    seed: Optional[int] = None,
    trials: Optional[int] = None,
    replications: Optional[int] = None,
    set: Optional[Mapping[str, Any]] = None,
    threads: Optional[int] = None,
    shard: Optional[str] = None,
    group_size: Optional[int] = None,
    checkpoint_every: Optional[int] = None,
    progress: Progress = True,
) -> Result:
    """`imsim experiment`: every cell of an experiment (`file`: a TOML
    file's path, TOML text or a dict shaped like one; `None`: the paper's
    matrix, experiments/paper.toml), its figures and summaries.

    `trials`, `replications`, `seed` and `set` override the file's, as the
    CLI's options do. `shard="K/N"` runs part K of N; run again, a shard is
    idempotent (it resumes, or does nothing when finished), as on the CLI."""
    path, owner = _out(out)
    argv = ["experiment", "--out", str(path)]
    argv += _opt("--seed", seed) + _opt("--trials", trials) + _opt("--replications", replications)
    argv += _opt("--threads", threads) + _opt("--shard", shard) + _opt("--group-size", group_size)
    argv += _opt("--checkpoint-every", checkpoint_every) + _sets(set) + (["--force"] if force else [])
    _call(argv, file, "experiment", progress)
    return Result(path, owner)


def resume(out: PathLike, *, threads: Optional[int] = None, progress: Progress = True) -> Result:
    """`imsim resume`: finishes the interrupted run or experiment in `out`
    from its checkpoints, bit-identically to an uninterrupted one."""
    _imsim.main(["resume", os.fspath(out)] + _opt("--threads", threads), _observer(progress))
    return Result(Path(out))


def merge(shards: Sequence[PathLike], out: PathLike, *, force: bool = False) -> Result:
    """`imsim merge`: the shards of an experiment put together in `out`,
    the bytes one machine's experiment writes."""
    _imsim.main(["merge", *[os.fspath(s) for s in shards], "--out", os.fspath(out)] + (["--force"] if force else []))
    return Result(Path(out))


def default_config() -> dict[str, Any]:
    """The embedded default configuration (the paper's setting) as a dict;
    changed and passed back as `config=`, it gives exactly the run a TOML
    file with the same keys gives."""
    return dict(json.loads(_imsim.default_config()))


def conditions() -> list[str]:
    """The conditions' names, as `run` takes them."""
    return list(_imsim.conditions())


def read_log(path: PathLike, channel: Optional[str] = None) -> Table:
    """The messages of one channel of a replication's MCAP log (e.g.
    `"/eval"`, `"/trial"`: a JSON channel's fields as columns), or of every
    channel (`topic`, times and raw payloads) when `channel` is `None`. The
    log is checked first, as `imsim inspect` checks it."""
    return Table(_imsim.read_log(os.fspath(path), channel))
