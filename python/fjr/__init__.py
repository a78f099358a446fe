"""fjr in Python: simulate, sweep and tune the flexible joint robot's closed loop at Rust speed.

The numbers are those of ``fjr sim`` bit for bit: the same Rust loop runs underneath (PyO3), with
the GIL released while it runs.

>>> import fjr
>>> p = fjr.Params.from_files(["config/paper.yaml"], overrides={"controller:gains.k_p": [12.0, 12.0]})
>>> run = fjr.simulate(p, duration=12.0)
>>> run["q1"][-1], run.metrics["settling_time"]
>>> fjr.check_gains(p).holding            # how many of the paper's 6 sufficient conditions hold
>>> df = fjr.sweep("examples/sweeps/stiffness_kp.yaml", out="runs.csv")   # resumable, tqdm bar

Modules: :mod:`fjr.core` (Params, simulate, check_gains), :mod:`fjr.sweep` (sweep specs, local
and Dask sweeps), :mod:`fjr.tune` (Optuna over the gains), :mod:`fjr.plot` (robustness maps).
"""

from ._fjr import ParamError, SpecError, __version__
from .core import (
    Condition,
    GainCheck,
    Params,
    SimResult,
    check_gains,
    simulate,
    simulate_many,
)
from .sweep import SweepSpec, sweep
from .tune import TuneResult, tune

__all__ = [
    "Condition",
    "GainCheck",
    "ParamError",
    "Params",
    "SimResult",
    "SpecError",
    "SweepSpec",
    "TuneResult",
    "__version__",
    "check_gains",
    "simulate",
    "simulate_many",
    "sweep",
    "tune",
]
