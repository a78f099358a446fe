"""Type stubs of the native module ``fjr._fjr`` (PyO3; python/src/lib.rs). Use the ``fjr``
package's wrappers (:class:`fjr.Params`, :func:`fjr.simulate`, :func:`fjr.sweep`, …); this module
is their engine."""

from os import PathLike
from typing import Any, Optional, Sequence, Union

__version__: str

class ParamError(ValueError):
    """A bad parameter, params file or override: the message names the node, the parameter, the
    value and the rule, word for word as ``fjr sim`` prints it after ``error:``."""

class SpecError(ValueError):
    """A bad sweep spec (the message names the field, as ``fjr sweep`` prints it after
    ``error: sweep spec FILE:``), or a result file that belongs to another spec or is finished."""

class Params:
    """Both nodes' parameters, resolved and validated as ``fjr sim --params-file … -p …``."""

    @staticmethod
    def from_files(files: Sequence[Union[str, PathLike]], overrides: Sequence[str] = ...) -> Params:
        """Reads params files (later ones override earlier ones) and applies ``NODE:NAME:=VALUE``
        overrides (they beat every file). Raises ParamError."""
    @staticmethod
    def from_texts(texts: Sequence[tuple[str, str]], overrides: Sequence[str] = ...) -> Params:
        """Like from_files, from (name, params-file text) pairs."""
    def with_overrides(self, overrides: Sequence[str]) -> Params:
        """A new configuration with more overrides (they win)."""
    def get(self, key: str) -> Any:
        """The value of ``NODE:NAME`` (NODE = plant or controller)."""
    def node(self, node: str) -> dict[str, Any]:
        """Every parameter of ``plant`` or ``controller``."""
    def texts(self) -> list[tuple[str, str]]:
        """(name, text) of the params files."""
    @property
    def files(self) -> list[str]:
        """The params files' names, in order."""
    @property
    def overrides(self) -> list[str]:
        """The overrides, in order."""

def simulate(params: Params, duration: float = 12.0, delay_periods: int = 0) -> dict[str, Any]:
    """Runs ``fjr sim``'s loop with the GIL released. Returns ``names`` (CSV columns), ``data``
    (little-endian f64 bytes per numeric column, in order), ``mode`` (list of str),
    ``metrics_json`` (``fjr sim --metrics-json``'s text) and ``diverged`` ((t, reason) or None)."""

def simulate_many(
    params: Sequence[Params], duration: float = 12.0, delay_periods: int = 0, threads: int = 0
) -> list[dict[str, Any]]:
    """simulate for each configuration on ``threads`` worker threads (0: every CPU)."""

def check_gains(params: Params) -> tuple[list[tuple[str, str, str, bool]], str]:
    """The conditions Eqs.(46), (47) at ω = 1 and 0, (57) lines 1–3 as (label, statement, detail,
    holds), and ``fjr check-gains``'s report text."""

class SweepSpec:
    """A parsed, validated sweep spec (the format of ``fjr sweep``)."""

    @staticmethod
    def parse(text: str, base_dir: Union[str, PathLike]) -> SweepSpec:
        """Parses YAML (or JSON) text; ``params_files`` relative to ``base_dir``. Raises SpecError."""
    @staticmethod
    def parse_portable(text: str, base_dir: Union[str, PathLike], files: Sequence[tuple[str, str]]) -> SweepSpec:
        """Parses with the params files' texts given as (path, text), not read from disk."""
    def portable(self) -> tuple[str, str, list[tuple[str, str]]]:
        """(text, base_dir, files): what parse_portable needs (what a Dask task carries)."""
    @property
    def runs(self) -> int:
        """Number of runs."""
    @property
    def header(self) -> list[str]:
        """The result table's columns."""
    @property
    def axes(self) -> list[str]:
        """The swept parameters' keys."""
    @property
    def source(self) -> tuple[str, str]:
        """The spec's text and folder."""
    @property
    def fingerprint(self) -> str:
        """What a resumed result file must carry."""
    @property
    def duration(self) -> float:
        """Simulated duration of every run [s]."""
    def values(self, i: int) -> list[float]:
        """The axes' values of run i."""
    def overrides(self, i: int) -> list[str]:
        """The overrides run i adds to the base configuration."""
    def run_lines(self, runs: Sequence[int], threads: int = 0) -> list[tuple[int, str]]:
        """Runs ``runs`` (GIL released, rayon): (run, CSV line) each, in the order given."""

class Journal:
    """A sweep's result file: OUT.partial while running, OUT once complete."""

    @staticmethod
    def open(out: Union[str, PathLike], spec: SweepSpec, fresh: bool = False) -> Journal:
        """Opens or resumes OUT (SpecError if OUT is finished or OUT.partial is another spec's)."""
    def done(self) -> list[int]:
        """The runs already in the file."""
    @property
    def complete(self) -> bool:
        """Every run is in."""
    @property
    def partial_path(self) -> str:
        """OUT.partial."""
    def append(self, rows: Sequence[tuple[int, str]]) -> None:
        """Appends (run, CSV line) pairs in one write."""
    def sorted_text(self) -> str:
        """Header and rows sorted by run."""
    def finish(self) -> str:
        """Writes OUT (sorted) and removes OUT.partial; returns OUT."""
    def discard(self) -> None:
        """Removes OUT.partial."""
