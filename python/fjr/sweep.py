"""Robustness maps: grids and seeded Monte Carlo sweeps over any plant or controller parameter,
on every core of this machine or on a Dask cluster, with the same rows either way.

The spec is the one ``fjr sweep SPEC.yaml`` reads (see README, "fjr in Python"): a YAML file, its
text, or a dict. Each run is judged by its metrics (diverged or not, overshoot, 2 % settling,
final error, max |τ|, excursion under the force event, motor energy) and by the gain checker's
verdict (Eqs.(46), (47), (57)); the result is one row per run.
"""

from __future__ import annotations

import functools
import io
import json
import os
from os import PathLike
from pathlib import Path
from typing import Any, Mapping, Optional, Union

from . import _fjr


class SweepSpec:
    """A parsed, validated sweep spec. A bad spec raises :class:`fjr.SpecError` (a
    ``ValueError``) naming the field, before anything runs."""

    __slots__ = ("_inner",)

    def __init__(self, inner: "_fjr.SweepSpec"):
        self._inner = inner

    @classmethod
    def from_file(cls, path: Union[str, PathLike]) -> "SweepSpec":
        """Reads a spec file; its ``params_files`` are relative to the file's folder."""
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as e:
            raise _fjr.SpecError(f"cannot read {path}: {e}") from None
        return cls(_fjr.SweepSpec.parse(text, str(path.parent)))

    @classmethod
    def from_yaml(cls, text: str, base_dir: Union[str, PathLike] = ".") -> "SweepSpec":
        """From a spec's YAML text; ``params_files`` relative to ``base_dir``."""
        return cls(_fjr.SweepSpec.parse(text, str(base_dir)))

    @classmethod
    def from_dict(cls, spec: Mapping[str, Any], base_dir: Union[str, PathLike] = ".") -> "SweepSpec":
        """From a dict of the spec's structure; ``params_files`` relative to ``base_dir``."""
        return cls(_fjr.SweepSpec.parse(json.dumps(spec), str(base_dir)))

    @property
    def runs(self) -> int:
        """Number of runs."""
        return self._inner.runs

    @property
    def axes(self) -> list[str]:
        """The swept parameters' keys (the axes' result columns), in order."""
        return self._inner.axes

    @property
    def header(self) -> list[str]:
        """The result table's columns."""
        return self._inner.header

    @property
    def fingerprint(self) -> str:
        """What a resumed result file must have been written for."""
        return self._inner.fingerprint

    @property
    def duration(self) -> float:
        """Simulated duration of every run [s]."""
        return self._inner.duration

    def values(self, run: int) -> list[float]:
        """The axes' values of a run (for a ``scale`` axis, the factor)."""
        return self._inner.values(run)

    def overrides(self, run: int) -> list[str]:
        """The ``NODE:NAME:=VALUE`` overrides a run adds to the base configuration."""
        return self._inner.overrides(run)

    def __repr__(self) -> str:
        return f"SweepSpec({self.runs} runs over {', '.join(self.axes)})"


def load_spec(spec: Union[SweepSpec, str, PathLike, Mapping]) -> SweepSpec:
    """A spec from a :class:`SweepSpec`, a file path or a dict."""
    if isinstance(spec, SweepSpec):
        return spec
    if isinstance(spec, Mapping):
        return SweepSpec.from_dict(spec)
    return SweepSpec.from_file(spec)


@functools.lru_cache(maxsize=16)
def _portable_spec(text: str, base_dir: str, files: tuple) -> "_fjr.SweepSpec":
    return _fjr.SweepSpec.parse_portable(text, base_dir, list(files))


def run_chunk(portable: tuple, runs: list, threads: int = 1) -> list:
    """One task: the (run, CSV line) pairs of ``runs``. Module-level, so that a Dask worker with
    ``fjr`` installed imports it; the spec travels as text with its params files' texts, so the
    worker needs no shared disk (and parses it once per process)."""
    text, base_dir, files = portable
    return _portable_spec(text, str(base_dir), tuple(tuple(f) for f in files)).run_lines(
        list(runs), threads
    )


def read_results(source):
    """Reads a sweep's result CSV (a path, or a file object) as the DataFrame :func:`sweep`
    returns: every number reads back as the very f64 the run computed."""
    import pandas as pd

    # pandas < 3 parses floats fast but inexactly unless asked; pandas 3 is exact by default
    # (and deprecates the argument).
    if int(pd.__version__.split(".")[0]) < 3:
        return pd.read_csv(source, float_precision="round_trip")
    return pd.read_csv(source)


def _table(text: str):
    return read_results(io.StringIO(text))


def sweep(
    spec: Union[SweepSpec, str, PathLike, Mapping],
    out: Union[str, PathLike, None] = None,
    *,
    threads: Optional[int] = None,
    client: Any = None,
    chunk_size: int = 100,
    progress: bool = True,
    fresh: bool = False,
    stop_after: Optional[int] = None,
):
    """Runs a sweep and returns its table (a pandas DataFrame, one row per run, sorted by run).

    - ``out``: a result file (``.csv``, or ``.parquet`` with pyarrow). Rows are written to
      ``OUT.partial`` as chunks finish; an interrupted sweep (Ctrl-C, a killed process) resumes
      where it stopped when called again with the same ``out``; ``OUT`` appears only when every
      run is in. ``fresh=True`` starts over.
    - ``threads``: worker threads of a local sweep (default: every core).
    - ``client``: a ``dask.distributed.Client``: chunks of ``chunk_size`` runs become tasks on
      its cluster (one thread per task). The rows equal a local sweep's, row for row.
    - ``progress``: a tqdm bar with the runs done and an ETA.
    - ``stop_after``: stop once this many runs are done in this call (the rest stays for a later
      call); returns None then.
    """
    from tqdm.auto import tqdm

    s = load_spec(spec)
    inner = s._inner
    journal = None
    parquet = out is not None and str(out).endswith(".parquet")
    if out is not None:
        journal = _fjr.Journal.open(str(out), inner, fresh)
        done = set(journal.done())
    else:
        done = set()
    lines: dict = {}
    todo = [i for i in range(s.runs) if i not in done]
    if stop_after is not None:
        todo = todo[: max(0, int(stop_after))]
    chunk_size = max(1, int(chunk_size))
    chunks = [todo[k : k + chunk_size] for k in range(0, len(todo), chunk_size)]
    bar = tqdm(total=s.runs, initial=len(done), disable=not progress, unit="run", desc="fjr sweep")

    def sink(rows):
        if journal is not None:
            journal.append(rows)
        else:
            lines.update(rows)
        bar.update(len(rows))

    try:
        if client is None:
            for c in chunks:
                sink(inner.run_lines(c, int(threads or 0)))
        else:
            from distributed import as_completed

            portable = inner.portable()
            futures = [client.submit(run_chunk, portable, c, 1, pure=False) for c in chunks]
            try:
                for fut in as_completed(futures):
                    sink(fut.result())
            finally:
                client.cancel([f for f in futures if not f.done()])
    finally:
        bar.close()

    header = ",".join(_quote(h) for h in s.header)
    if journal is None:
        if len(lines) < s.runs:
            return None
        text = header + "\n" + "".join(lines[i] + "\n" for i in sorted(lines))
        return _table(text)
    if not journal.complete:
        return None
    if parquet:
        df = _table(journal.sorted_text())
        tmp = str(out) + ".tmp"
        df.to_parquet(tmp, index=False)
        os.replace(tmp, out)
        journal.discard()
        return df
    path = journal.finish()
    return _table(Path(path).read_text())


def _quote(s: str) -> str:
    if any(c in s for c in ',"\n\r'):
        return '"' + s.replace('"', '""') + '"'
    return s
