"""A gain tuner: an Optuna study over the controller's gains, each trial a small Monte Carlo sweep
over a set of uncertain robots (the same robots for every trial), divergence counted as a failed
trial. A thin layer over :func:`fjr.sweep`: no engine of its own."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence, Union

from .core import GainCheck, Params, _override_list, _yaml_value, check_gains
from .sweep import SweepSpec, sweep

OBJECTIVES = ("settling", "overshoot", "energy")


@dataclass
class TuneResult:
    """What :func:`tune` found."""

    best_gains: dict
    """Gain key → value of the best trial (as given to :func:`tune`'s ``gains``)."""
    best_value: float
    """Its objective over the robots."""
    baseline_value: float
    """The base configuration's objective over the same robots (nan if a robot diverged)."""
    verdict: GainCheck
    """The gain checker's verdict for the best gains on the base robot."""
    best_params: Params
    """The base configuration with the best gains."""
    study: Any = field(repr=False)
    """The Optuna study (every trial, for plots and more)."""
    objective: str = "settling"


def _objective_of_rows(df, objective: str, aggregate: str, duration: float) -> float:
    """One trial's value from its robots' rows; nan (a failed trial) if any robot diverged."""
    if (df["status"] != "ok").any():
        return float("nan")
    if objective == "settling":
        # Settling time of the slower joint; a joint that never settles counts the whole run.
        per = df[["settling_time1", "settling_time2"]].fillna(duration).max(axis=1)
        per = per.where(df["settled"].astype(bool), duration)
    elif objective == "overshoot":
        per = df[["overshoot_pct1", "overshoot_pct2"]].max(axis=1)
    elif objective == "energy":
        per = df["energy"]
    else:
        raise ValueError(f"objective {objective!r}: must be one of {', '.join(OBJECTIVES)}")
    return float(per.max() if aggregate == "max" else per.mean())


def _gain_override(base: Params, key: str, value: float, scale: bool) -> str:
    node, name = key.split(":", 1)
    idx = None
    if name.endswith("]") and "[" in name:
        name, i = name[:-1].split("[")
        idx = int(i)
    look = "plant" if node == "plant" else "controller"
    current = base[f"{look}:{name}"]
    if isinstance(current, list):
        new = [
            (c * value if scale else value) if idx is None or k == idx else c
            for k, c in enumerate(current)
        ]
    else:
        new = current * value if scale else value
    return f"{node}:{name}:={_yaml_value(new)}"


def tune(
    params_files: Union[str, PathLike, Sequence[Union[str, PathLike]]],
    gains: Mapping[str, Any],
    robots: Mapping[str, Any],
    *,
    overrides: Any = None,
    n_robots: int = 8,
    seed: int = 0,
    objective: str = "settling",
    aggregate: str = "mean",
    n_trials: int = 30,
    duration: float = 12.0,
    sampler_seed: int = 0,
    threads: Optional[int] = None,
    client: Any = None,
    progress: bool = False,
) -> TuneResult:
    """Tunes gains over uncertain robots with Optuna (TPE, seeded).

    - ``params_files`` (+ ``overrides``): the base configuration, as for :class:`fjr.Params`.
    - ``gains``: key → ``(lo, hi)`` (absolute, every element of an array gain), ``(lo, hi,
      "log")``, or ``{"scale": [lo, hi]}`` (× the base value); keys as in a sweep spec
      (``controller:gains.k_p``, ``controller:gains.alpha1[0]``).
    - ``robots``: the uncertain robots, as a sweep spec's ``parameters`` (e.g.
      ``{"plant:model.stiffness": {"scale": [0.5, 1.5]}}``): ``n_robots`` drawn with ``seed``,
      the same set for every trial.
    - ``objective``: ``settling`` (2 % settling time of the slower joint, s), ``overshoot`` (%),
      ``energy`` (J); ``aggregate``: ``mean`` or ``max`` (worst case) over the robots. A trial
      in which any robot diverges fails (Optuna state FAIL) and is never the best.
    - ``threads`` / ``client``: as :func:`fjr.sweep` (a Dask client runs each trial's robots on
      the cluster).
    """
    import optuna

    if objective not in OBJECTIVES:
        raise ValueError(f"objective {objective!r}: must be one of {', '.join(OBJECTIVES)}")
    if aggregate not in ("mean", "max"):
        raise ValueError(f"aggregate {aggregate!r}: must be mean or max")
    if isinstance(params_files, (str, PathLike)):
        params_files = [params_files]
    files = [str(Path(f).resolve()) for f in params_files]
    base_overrides = _override_list(overrides)
    base = Params.from_files(files, base_overrides)

    space = {}
    for key, g in gains.items():
        if isinstance(g, Mapping) and "scale" in g:
            lo, hi = g["scale"]
            space[key] = (float(lo), float(hi), bool(g.get("log", False)), True)
        else:
            lo, hi, *rest = g
            space[key] = (float(lo), float(hi), bool(rest and rest[0] == "log"), False)

    def run_robots(extra: list) -> float:
        spec = SweepSpec.from_dict(
            {
                "base": {"params_files": files, "overrides": base_overrides + extra},
                "duration": duration,
                "design": "monte_carlo",
                "samples": int(n_robots),
                "seed": int(seed),
                "parameters": dict(robots),
            }
        )
        df = sweep(spec, threads=threads, client=client, progress=False)
        return _objective_of_rows(df, objective, aggregate, duration)

    def overrides_of(values: Mapping[str, float]) -> list:
        return [_gain_override(base, k, v, space[k][3]) for k, v in values.items()]

    def trial_fn(trial):
        values = {k: trial.suggest_float(k, lo, hi, log=log) for k, (lo, hi, log, _) in space.items()}
        v = run_robots(overrides_of(values))
        return v  # nan: a robot diverged -> the trial fails

    baseline = run_robots([])
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        direction="minimize", sampler=optuna.samplers.TPESampler(seed=sampler_seed)
    )
    # The base gains are the first trial when they lie in the search space.
    base_values = {}
    for k, (lo, hi, _, sc) in space.items():
        if sc:
            base_values[k] = 1.0
        else:
            node, name = k.split(":", 1)
            look = "plant" if node == "plant" else "controller"
            nm, idx = name, None
            if name.endswith("]") and "[" in name:
                nm, i = name[:-1].split("[")
                idx = int(i)
            cur = base[f"{look}:{nm}"]
            if isinstance(cur, list):
                cur = cur[idx] if idx is not None else (cur[0] if len(set(cur)) == 1 else None)
            base_values[k] = cur
    if all(v is not None and space[k][0] <= v <= space[k][1] for k, v in base_values.items()):
        study.enqueue_trial(base_values)
    study.optimize(trial_fn, n_trials=int(n_trials), show_progress_bar=progress)
    done = [t for t in study.trials if t.value is not None and not math.isnan(t.value)]
    if not done:
        raise RuntimeError("every trial diverged on some robot: widen or move the gain ranges")
    best = study.best_trial
    best_params = base.with_overrides(overrides_of(best.params))
    return TuneResult(
        best_gains=dict(best.params),
        best_value=float(best.value),
        baseline_value=baseline,
        verdict=check_gains(best_params),
        best_params=best_params,
        study=study,
        objective=objective,
    )
