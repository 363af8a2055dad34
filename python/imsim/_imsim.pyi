"""Typed stub of the native module `imsim._imsim` (python/src/lib.rs)."""

from typing import Any, Callable, Optional

__version__: str

class _ArrowTable:
    """An Arrow table (pyo3-arrow's): an Arrow PyCapsule stream."""

    num_rows: int
    column_names: list[str]
    def __arrow_c_stream__(self, requested_schema: Any = None) -> Any: ...
    def __arrow_c_schema__(self) -> Any: ...

def main(argv: list[str], progress: Optional[Callable[[dict[str, Any]], Any]] = None) -> None:
    """Runs `imsim ARGV...` in this process (GIL released, Ctrl-C checkpoints)."""

def default_config() -> str:
    """The embedded default configuration as JSON."""

def toml_of_json(json: str, what: str) -> str:
    """The TOML text of a JSON table."""

def conditions() -> list[str]:
    """The conditions' names."""

def replications(dir: str) -> _ArrowTable:
    """`replications.csv` of the job in `dir`."""

def cells(dir: str) -> Optional[_ArrowTable]:
    """`cells.csv` (or `variants.csv`) of the experiment in `dir`; a run's one cell."""

def evaluations(dir: str) -> _ArrowTable:
    """The evaluations table of the finished job in `dir`."""

def read_log(path: str, channel: Optional[str] = None) -> _ArrowTable:
    """One channel's (or every channel's) messages of an MCAP log."""
