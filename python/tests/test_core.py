"""fjr.simulate, fjr.check_gains, fjr.Params: the numbers of `fjr sim`, bit for bit, and the
CLI's errors as Python exceptions."""

import csv
import json
import subprocess
import threading
import time

import numpy as np
import pytest

import fjr
from conftest import PAPER, ROOT


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def assert_equals_cli_csv(run, path):
    header, rows = read_csv(path)
    assert header == run.columns
    assert len(rows) == run.steps
    for j, name in enumerate(header):
        text = [r[j] for r in rows]
        if name == "mode":
            assert list(run[name]) == text
        else:
            # The CSV holds the shortest text that reads back as the same f64: parsing it gives the
            # very bits the run computed. 0 difference, NaN in the same places.
            cli = np.array([float(x) for x in text])
            assert np.array_equal(cli, run[name], equal_nan=True), name
            assert cli.tobytes() == run[name].tobytes(), name


@pytest.mark.parametrize(
    "files, overrides, delay",
    [
        (["config/paper.yaml"], {}, 0),
        (["config/paper.yaml", "config/scenarios/no_s.yaml"], {"controller:gains.k_p": [12.0, 12.0]}, 0),
        (["config/paper.yaml"], {}, 3),
        (["config/paper.yaml", "config/scenarios/paper_literal.yaml"], {}, 0),  # diverges
    ],
)
def test_simulate_equals_fjr_sim_bit_for_bit(tmp_path, fjr_bin, files, overrides, delay):
    csv_path, json_path = tmp_path / "run.csv", tmp_path / "run.json"
    cmd = [str(fjr_bin), "sim", "--csv", str(csv_path), "--metrics-json", str(json_path)]
    for f in files:
        cmd += ["--params-file", f]
    p = fjr.Params.from_files([ROOT / f for f in files], overrides=overrides)
    for o in p.overrides:
        cmd += ["-p", o]
    cmd += ["--delay-periods", str(delay)]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    run = fjr.simulate(p, duration=12.0, delay_periods=delay)
    assert out.returncode == (3 if run.diverged else 0), out.stderr
    assert_equals_cli_csv(run, csv_path)
    assert run.metrics == json.loads(json_path.read_text())
    if run.diverged:
        assert run.steps < 12000 and run.metrics["diverged_at"] == run.diverged[0]


def test_law_argument_is_the_controller_law_override(tmp_path, fjr_bin):
    csv_path = tmp_path / "pd.csv"
    subprocess.run(
        [str(fjr_bin), "sim", "--params-file", "config/paper.yaml", "-p", "controller:law:=motor_pd",
         "--duration", "2", "--csv", str(csv_path)],
        cwd=ROOT, check=True, capture_output=True,
    )
    run = fjr.simulate(fjr.Params.from_files([PAPER]), duration=2.0, law="motor_pd")
    assert_equals_cli_csv(run, csv_path)


def cli_error(fjr_bin, *args):
    out = subprocess.run([str(fjr_bin), "sim", "--duration", "0.01", *args], cwd=ROOT,
                         capture_output=True, text=True)
    assert out.returncode == 2
    return out.stderr.strip().removeprefix("error: ")


@pytest.mark.parametrize(
    "overrides, cli_args",
    [
        ({"controller:gains.k_p": [1.0, -2.0]}, ["-p", "controller:gains.k_p:=[1.0, -2.0]"]),
        ({"plant:integration.substeps": 0}, ["-p", "plant:integration.substeps:=0"]),
        ({"controller:law": "pid"}, ["-p", "controller:law:=pid"]),
        ({"controller:gains.k_q": 1.0}, ["-p", "controller:gains.k_q:=1.0"]),
        ({"plant:model.stiffness": [100.0]}, ["-p", "plant:model.stiffness:=[100.0]"]),
        ({"robot:gains.k_p": 1.0}, ["-p", "robot:gains.k_p:=1.0"]),
        ({"controller:gains.k_d": [2.0, float("inf")]}, ["-p", "controller:gains.k_d:=[2.0, .inf]"]),
    ],
)
def test_errors_are_value_errors_with_the_clis_message(fjr_bin, overrides, cli_args):
    with pytest.raises(fjr.ParamError) as e:
        fjr.Params.from_files([PAPER], overrides=overrides)
    assert isinstance(e.value, ValueError)
    assert str(e.value) == cli_error(fjr_bin, "--params-file", "config/paper.yaml", *cli_args)


def test_a_bad_file_is_the_clis_error(tmp_path, fjr_bin):
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**/fjr_controller_node:\n  ros__parameters:\n    law: 3\n")
    with pytest.raises(ValueError) as e:
        fjr.Params.from_files([PAPER, bad])
    assert str(e.value) == cli_error(fjr_bin, "--params-file", "config/paper.yaml", "--params-file", str(bad))
    with pytest.raises(fjr.ParamError, match="cannot read"):
        fjr.Params.from_files([tmp_path / "missing.yaml"])
    with pytest.raises(fjr.ParamError, match="--duration -1: must be finite and > 0"):
        fjr.simulate(fjr.Params.from_files([PAPER]), duration=-1.0)


def test_params_from_dict_equal_the_same_values_from_a_file(tmp_path):
    from_dict = fjr.Params.from_dict(
        {"controller": {"gains": {"k_p": [12, 12]}, "law": "unified_no_s"}, "plant": {"model.link_mass": [2.5, 1.5]}}
    )
    f = tmp_path / "p.yaml"
    f.write_text(
        "/**/fjr_controller_node:\n  ros__parameters:\n    gains: {k_p: [12.0, 12.0]}\n    law: unified_no_s\n"
        "/**/fjr_plant_node:\n  ros__parameters:\n    model: {link_mass: [2.5, 1.5]}\n"
    )
    from_file = fjr.Params.from_files([f])
    assert from_dict.node("controller") == from_file.node("controller")
    assert from_dict.node("plant") == from_file.node("plant")
    assert from_dict["controller:gains.k_p"] == [12.0, 12.0]
    a, b = fjr.simulate(from_dict, duration=1.0), fjr.simulate(from_file, duration=1.0)
    assert all(np.array_equal(a[c], b[c]) for c in a)


def test_check_gains_is_the_clis_verdict(fjr_bin):
    g = fjr.check_gains(fjr.Params.from_files([PAPER]))
    out = subprocess.run([str(fjr_bin), "check-gains", "--params-file", "config/paper.yaml"],
                         cwd=ROOT, capture_output=True, text=True, check=True).stdout
    assert g.report == out
    assert [c.label for c in g] == ["Eq.(46)", "Eq.(47) at ω = 1", "Eq.(47) at ω = 0",
                                    "Eq.(57) line 1", "Eq.(57) line 2", "Eq.(57) line 3"]
    assert [c.holds for c in g] == [False, False, False, False, True, False]
    assert g.holding == 1 and not g.all_hold
    assert all(c.detail for c in g)
    # Gains that satisfy Eq.(57) line 1: a larger λ_θ moves the verdict.
    g2 = fjr.check_gains(fjr.Params.from_files([PAPER], overrides={"controller:gains.lambda_theta": 20.0}))
    assert g2.as_dict()["Eq.(57) line 1"] and g2.holding > g.holding


def test_simulate_many_equals_simulate_and_uses_the_cores():
    ps = [fjr.Params.from_files([PAPER], overrides={"controller:gains.k_p": [k, k]}) for k in (6.0, 10.0, 14.0, 18.0)]
    many = fjr.simulate_many(ps, duration=2.0, threads=2)
    for p, m in zip(ps, many):
        one = fjr.simulate(p, duration=2.0)
        assert all(np.array_equal(one[c], m[c]) for c in one) and one.metrics == m.metrics
    assert not np.array_equal(many[0]["q1"], many[1]["q1"])


def test_the_gil_is_released_while_simulating():
    """With forced switches off (a switch interval of 1000 s), another Python thread runs only
    when the running one lets go of the GIL. A counting thread that gives the GIL back after each
    step (sleep(0)) advances during a call to simulate only if simulate releases the GIL; holding
    it, the count before and after the call would be equal."""
    import sys

    p = fjr.Params.from_files([PAPER])
    state = {"n": 0, "stop": False}

    def count():
        while not state["stop"]:
            state["n"] += 1
            time.sleep(0)

    old = sys.getswitchinterval()
    sys.setswitchinterval(1000.0)
    t = threading.Thread(target=count)
    try:
        t.start()
        before = state["n"]
        fjr.simulate_many([p] * 4, duration=12.0, threads=1)
        after = state["n"]
    finally:
        state["stop"] = True
        sys.setswitchinterval(old)
        t.join()
    assert after > before
