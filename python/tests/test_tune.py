"""fjr.tune: an Optuna study over gains across uncertain robots; its best value is the value the
sweep gives for the best gains (re-evaluated independently), never worse than the base gains',
and its verdict is the checker's for those gains."""


import pytest

import fjr
from fjr.tune import _objective_of_rows
from conftest import PAPER

ROBOTS = {"plant:model.stiffness": {"scale": [0.7, 1.3]}, "plant:model.link_mass": {"scale": [0.9, 1.1]}}


def test_tune_finds_gains_no_worse_than_the_base_and_reports_their_verdict():
    pytest.importorskip("optuna")
    r = fjr.tune(
        PAPER,
        gains={"controller:gains.k_p": (5.0, 30.0), "controller:gains.lambda_theta": (1.0, 8.0, "log")},
        robots=ROBOTS,
        n_robots=3,
        seed=5,
        objective="overshoot",
        n_trials=6,
        duration=6.0,
        threads=2,
    )
    assert set(r.best_gains) == {"controller:gains.k_p", "controller:gains.lambda_theta"}
    assert 5.0 <= r.best_gains["controller:gains.k_p"] <= 30.0
    assert r.best_value <= r.baseline_value
    # The best value is what a sweep of the same robots with the best gains gives.
    spec = {
        "base": {"params_files": [str(PAPER)], "overrides": r.best_params.overrides},
        "duration": 6.0, "design": "monte_carlo", "samples": 3, "seed": 5, "parameters": ROBOTS,
    }
    again = _objective_of_rows(fjr.sweep(spec, progress=False), "overshoot", "mean", 6.0)
    assert again == r.best_value
    assert r.best_params["controller:gains.k_p"] == [r.best_gains["controller:gains.k_p"]] * 2
    assert [c.holds for c in r.verdict] == [c.holds for c in fjr.check_gains(r.best_params)]
    assert len(r.study.trials) == 6


def test_a_diverging_robot_fails_the_trial():
    pytest.importorskip("optuna")
    # paper_literal diverges: every trial fails, and the tuner says so instead of returning one.
    with pytest.raises(RuntimeError, match="every trial diverged"):
        fjr.tune(
            [PAPER, PAPER.parent / "scenarios" / "paper_literal.yaml"],
            gains={"controller:gains.k_p": (8.0, 12.0)},
            robots={"plant:model.stiffness": {"scale": [0.9, 1.1]}},
            n_robots=2, n_trials=2, duration=12.0,
        )
