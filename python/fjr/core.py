"""Parameters, one run and the gain checker: ``fjr sim`` and ``fjr check-gains`` as Python calls."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from os import PathLike
from typing import Any, Iterator, NamedTuple, Optional, Sequence, Union

import numpy as np

from . import _fjr

Overrides = Union[Mapping[str, Any], Sequence[str], None]


def _yaml_value(v: Any) -> str:
    """A Python value as the YAML text of a ``-p NODE:NAME:=VALUE`` override."""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if math.isnan(x):
            return ".nan"
        if math.isinf(x):
            return ".inf" if x > 0 else "-.inf"
        return repr(x)
    if isinstance(v, str):
        return v  # raw YAML, as on the command line
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_yaml_value(x) for x in v) + "]"
    raise TypeError(f"cannot pass {type(v).__name__} {v!r} as a parameter value")


def _override_list(overrides: Overrides) -> list[str]:
    """``{"controller:gains.k_p": [12, 12]}`` or ``["controller:gains.k_p:=[12, 12]"]`` as the
    CLI's ``NODE:NAME:=VALUE`` strings."""
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        return [f"{k}:={_yaml_value(v)}" for k, v in overrides.items()]
    if isinstance(overrides, str):
        return [overrides]
    return [str(o) for o in overrides]


class Params:
    """A configuration of both nodes, as ``fjr sim --params-file … -p …`` resolves it.

    Build it with :meth:`from_files` or :meth:`from_dict`; a bad value raises
    :class:`fjr.ParamError` (a ``ValueError``) with the CLI's message: the node, the parameter,
    the value and the rule. Overrides are ``{"NODE:NAME": value}`` (NODE = ``plant``,
    ``controller`` or ``all``) or the CLI's ``"NODE:NAME:=VALUE"`` strings; they beat every file.
    """

    __slots__ = ("_inner",)

    def __init__(self, inner: "_fjr.Params"):
        self._inner = inner

    @classmethod
    def from_files(
        cls, files: Sequence[Union[str, PathLike]], overrides: Overrides = None
    ) -> "Params":
        """ROS 2 params files (later ones override earlier ones) plus overrides."""
        if isinstance(files, (str, PathLike)):
            files = [files]
        return cls(_fjr.Params.from_files([str(f) for f in files], _override_list(overrides)))

    @classmethod
    def from_dict(
        cls, params: Mapping[str, Any], overrides: Overrides = None, name: str = "<dict>"
    ) -> "Params":
        """From a dict: either ``{"plant": {...}, "controller": {...}, "all": {...}}`` (nested or
        dotted names, e.g. ``{"controller": {"gains": {"k_p": [12.0, 12.0]}}}``) on top of the
        declared defaults, or a whole params-file mapping (``{"/**/fjr_plant_node":
        {"ros__parameters": {...}}}``)."""
        sections = {"plant": "/**/fjr_plant_node", "controller": "/**/fjr_controller_node", "all": "/**"}
        if all(k in sections for k in params):
            doc = {sections[k]: {"ros__parameters": v} for k, v in params.items()}
        else:
            doc = dict(params)
        # JSON is YAML: the params-file parser reads it as it reads a file.
        text = json.dumps(doc, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o))
        return cls(_fjr.Params.from_texts([(name, text)], _override_list(overrides)))

    @classmethod
    def from_texts(cls, texts: Sequence[tuple], overrides: Overrides = None) -> "Params":
        """From (name, params-file text) pairs."""
        return cls(_fjr.Params.from_texts([tuple(t) for t in texts], _override_list(overrides)))

    def with_overrides(self, overrides: Overrides) -> "Params":
        """A copy with more overrides (they win over this configuration's)."""
        return Params(self._inner.with_overrides(_override_list(overrides)))

    def __getitem__(self, key: str) -> Any:
        """``params["controller:gains.k_p"]`` → ``[10.0, 10.0]``."""
        return self._inner.get(key)

    def node(self, node: str) -> dict:
        """Every parameter of ``"plant"`` or ``"controller"``: name → value."""
        return self._inner.node(node)

    @property
    def files(self) -> list[str]:
        """The params files, in order."""
        return self._inner.files

    @property
    def overrides(self) -> list[str]:
        """The overrides as ``NODE:NAME:=VALUE`` strings, in order."""
        return self._inner.overrides

    def __repr__(self) -> str:
        return f"Params(files={self.files!r}, overrides={self.overrides!r})"


def _as_params(p: Union[Params, str, PathLike, Sequence]) -> Params:
    if isinstance(p, Params):
        return p
    if isinstance(p, (str, PathLike)):
        return Params.from_files([p])
    return Params.from_files(list(p))


class SimResult(Mapping):
    """One run: a NumPy array per column of ``fjr sim``'s CSV (``t``, ``q1``, … ``mode``), in
    the CSV's order, plus the metrics (``fjr sim --metrics-json``'s dict) and the divergence.

    ``run["q1"]`` is a float64 array, ``run["mode"]`` an array of str; ``run.to_pandas()`` is the
    CSV as a DataFrame. A diverged run holds the samples up to the divergence (as the CSV does)
    and ``run.diverged == (t, reason)``.
    """

    def __init__(self, raw: dict):
        names = raw["names"]
        numeric = [n for n in names if n != "mode"]
        cols = {n: np.frombuffer(b, dtype="<f8") for n, b in zip(numeric, raw["data"])}
        cols["mode"] = np.array(raw["mode"], dtype=str)
        self._columns = {n: cols[n] for n in names}
        self.metrics: dict = json.loads(raw["metrics_json"])
        self.diverged: Optional[tuple] = raw["diverged"]

    def __getitem__(self, name: str) -> np.ndarray:
        return self._columns[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __len__(self) -> int:
        return len(self._columns)

    @property
    def columns(self) -> list[str]:
        """Column names in CSV order."""
        return list(self._columns)

    @property
    def steps(self) -> int:
        """Number of control periods recorded."""
        return len(self._columns["t"])

    def to_pandas(self):
        """The run as a pandas DataFrame, one row per control period."""
        import pandas as pd

        return pd.DataFrame(self._columns)

    def __repr__(self) -> str:
        d = "" if self.diverged is None else f", diverged at t = {self.diverged[0]:.4f} s"
        return f"SimResult({self.steps} periods, {len(self)} columns{d})"


def simulate(
    params: Union[Params, str, PathLike],
    duration: float = 12.0,
    law: Optional[str] = None,
    delay_periods: int = 0,
) -> SimResult:
    """Runs the closed loop offline, exactly as ``fjr sim`` does (the GIL is released).

    ``law`` overrides ``controller:law`` (``unified``, ``unified_no_s``, ``motor_pd``, ``rrc``);
    ``delay_periods`` makes every command act that many periods after its state (``fjr sim
    --delay-periods``).
    """
    p = _as_params(params)
    if law is not None:
        p = p.with_overrides({"controller:law": law})
    return SimResult(_fjr.simulate(p._inner, float(duration), int(delay_periods)))


def simulate_many(
    params: Sequence[Union[Params, str, PathLike]],
    duration: float = 12.0,
    law: Optional[str] = None,
    delay_periods: int = 0,
    threads: Optional[int] = None,
) -> list[SimResult]:
    """:func:`simulate` for many configurations at once on ``threads`` cores (default: all),
    with the GIL released; results in the order given, each equal to its own ``simulate``."""
    ps = [_as_params(p) for p in params]
    if law is not None:
        ps = [p.with_overrides({"controller:law": law}) for p in ps]
    raws = _fjr.simulate_many(
        [p._inner for p in ps], float(duration), int(delay_periods), int(threads or 0)
    )
    return [SimResult(r) for r in raws]


class Condition(NamedTuple):
    """One of the paper's sufficient stability conditions, evaluated."""

    label: str
    """e.g. ``"Eq.(47) at ω = 1"``."""
    statement: str
    """The inequality in words."""
    detail: str
    """Both sides and what they are made of."""
    holds: bool
    """Whether it holds."""


class GainCheck(Sequence):
    """``fjr check-gains`` as data: the conditions Eqs.(46), (47) at ω = 1 and 0, (57) lines
    1–3, in that order. The conditions are sufficient, not necessary: a failure means the paper's
    proof does not cover the configuration, not that the loop is unstable."""

    def __init__(self, conditions: list[Condition], report: str):
        self.conditions = conditions
        self.report = report
        """The CLI's printed report, word for word."""

    def __getitem__(self, i):
        return self.conditions[i]

    def __len__(self) -> int:
        return len(self.conditions)

    @property
    def holding(self) -> int:
        """How many conditions hold."""
        return sum(c.holds for c in self.conditions)

    @property
    def all_hold(self) -> bool:
        """True when every condition holds (the proof covers this configuration)."""
        return all(c.holds for c in self.conditions)

    def as_dict(self) -> dict:
        """label → holds."""
        return {c.label: c.holds for c in self.conditions}

    def __repr__(self) -> str:
        return f"GainCheck({self.holding} of {len(self)} conditions hold)"


def check_gains(params: Union[Params, str, PathLike]) -> GainCheck:
    """Evaluates the paper's stability conditions Eqs.(46), (47), (57) for a configuration."""
    conds, report = _fjr.check_gains(_as_params(params)._inner)
    return GainCheck([Condition(*c) for c in conds], report)
