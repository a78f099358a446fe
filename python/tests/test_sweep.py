"""fjr.sweep: the rows of `fjr sweep`, resumable result files, refusals as SpecError, and a Dask
LocalCluster giving the local sweep's rows, row for row."""

import os
import signal
import subprocess
import sys
import textwrap

import pandas as pd
import pytest

import fjr
from fjr.sweep import read_results
from conftest import PAPER, ROOT

GRID = {
    "base": {"params_files": [str(PAPER)]},
    "duration": 3.0,
    "design": "grid",
    "parameters": {
        "all:model.stiffness": {"scale": [0.5, 1.5], "steps": 4},
        "controller:gains.k_p": {"range": [2.0, 40.0], "steps": 3, "spacing": "log"},
    },
}


def mc(samples, duration=1.0):
    return {
        "base": {"params_files": [str(PAPER)], "overrides": ["controller:gains.k_d:=[2.5, 2.5]"]},
        "duration": duration,
        "design": "monte_carlo",
        "samples": samples,
        "seed": 11,
        "parameters": {
            "plant:model.stiffness": {"scale": [0.5, 1.5]},
            "plant:model.link_mass[1]": {"scale": [0.7, 1.3]},
            "controller:gains.k_p": {"range": [2.0, 40.0], "spacing": "log"},
        },
    }


def write_spec(tmp_path, spec, name="spec.yaml"):
    import json

    f = tmp_path / name
    f.write_text(json.dumps(spec))  # JSON is YAML
    return f


def test_sweep_rows_equal_the_clis_csv(tmp_path, fjr_bin):
    f = write_spec(tmp_path, GRID)
    out = tmp_path / "cli.csv"
    subprocess.run([str(fjr_bin), "sweep", str(f), "-o", str(out)], check=True, capture_output=True)
    cli = read_results(out)
    py = fjr.sweep(f, progress=False)
    pd.testing.assert_frame_equal(py, cli, check_exact=True)
    assert list(py.columns[:3]) == ["run", "all:model.stiffness", "controller:gains.k_p"]
    assert len(py) == 12 and (py["status"] == "ok").all()
    # The paper's own point (scale 1, k_p 10 is not on this grid) aside, the map is not uniform:
    # the softest gain on the softest robot does not settle, some runs do.
    assert py["settled"].any() and not py["settled"].all()
    # The checker's verdict per run: Eq.(57) line 2 holds everywhere on this slice, line 1 nowhere.
    assert py["eq57_line2"].all() and not py["eq57_line1"].any()


def test_a_run_of_a_sweep_is_the_simulation_of_its_overrides():
    s = fjr.SweepSpec.from_dict(GRID)
    df = fjr.sweep(s, progress=False, threads=2)
    for run in (0, 7, 11):
        p = fjr.Params.from_files([PAPER], overrides=s.overrides(run))
        r = fjr.simulate(p, duration=3.0)
        row = df.iloc[run]
        assert row["run"] == run
        assert row["max_abs_tau1"] == abs(r["tau1"]).max()
        assert row["final_error_norm"] == r.metrics["final_error_norm"]
        assert row["overshoot_pct2"] == r.metrics["overshoot_pct"][1]
        assert fjr.check_gains(p).holding == row["conditions_holding"]


def test_an_interrupted_sweep_resumes_where_it_stopped(tmp_path):
    whole = fjr.sweep(mc(40), progress=False)
    out = tmp_path / "runs.csv"
    assert fjr.sweep(mc(40), out, stop_after=15, chunk_size=5, progress=False) is None
    assert not out.exists()
    partial = tmp_path / "runs.csv.partial"
    assert len(partial.read_text().splitlines()) == 2 + 15
    resumed = fjr.sweep(mc(40), out, chunk_size=5, progress=False)
    assert not partial.exists()
    pd.testing.assert_frame_equal(resumed, whole, check_exact=True)
    pd.testing.assert_frame_equal(read_results(out), whole, check_exact=True)
    with pytest.raises(fjr.SpecError, match="exists"):
        fjr.sweep(mc(40), out, progress=False)
    other = mc(40)
    other["seed"] = 12
    assert fjr.sweep(other, tmp_path / "o.csv", stop_after=3, progress=False) is None
    with pytest.raises(fjr.SpecError, match="different spec"):
        fjr.sweep(mc(40), tmp_path / "o.csv", progress=False)


def test_a_killed_python_sweep_resumes(tmp_path):
    spec = write_spec(tmp_path, mc(60, duration=12.0))
    out = tmp_path / "k.csv"
    partial = tmp_path / "k.csv.partial"
    script = textwrap.dedent(
        f"""
        import fjr
        fjr.sweep({str(spec)!r}, {str(out)!r}, threads=1, chunk_size=1, progress=False)
        """
    )
    child = subprocess.Popen([sys.executable, "-c", script], cwd=tmp_path)
    rows = 0
    while rows == 0 and child.poll() is None:
        rows = max(0, len(partial.read_text().splitlines()) - 2) if partial.exists() else 0
    early = child.poll() is not None
    child.send_signal(signal.SIGKILL)
    child.wait()
    if not early:
        assert not out.exists() and partial.exists()
    resumed = fjr.sweep(spec, out, progress=False)
    pd.testing.assert_frame_equal(resumed, fjr.sweep(spec, progress=False), check_exact=True)


def test_parquet_output(tmp_path):
    pytest.importorskip("pyarrow")
    out = tmp_path / "runs.parquet"
    df = fjr.sweep(GRID, out, progress=False)
    assert not (tmp_path / "runs.parquet.partial").exists()
    pd.testing.assert_frame_equal(pd.read_parquet(out), df, check_exact=True)


def cli_message(fjr_bin, spec_file):
    out = subprocess.run([str(fjr_bin), "sweep", str(spec_file)], capture_output=True, text=True)
    assert out.returncode == 2
    return out.stderr.strip().removeprefix(f"error: sweep spec {spec_file}: ")


@pytest.mark.parametrize(
    "change",
    [
        {"parameters": {"plant:model.stifness": {"range": [50, 150], "steps": 3}}},
        {"parameters": {"controller:gains.k_p": {"range": [20, 5], "steps": 3}}},
        {"parameters": {"controller:gains.k_p": {"range": [5, 5], "steps": 3}}},
        {"parameters": {"controller:gains.k_p": {"range": [5, "ten"], "steps": 3}}},
        {"parameters": {"controller:gains.k_p": {"range": [-5, 10], "steps": 3}}},
        {"parameters": {}},
        {"design": "monte_carlo", "samples": 0, "seed": 1, "parameters": {"controller:gains.k_p": {"range": [5, 10]}}},
        {"duration": "long"},
    ],
)
def test_bad_specs_raise_spec_error_with_the_clis_message(tmp_path, fjr_bin, change):
    spec = dict(GRID, **change)
    f = write_spec(tmp_path, spec)
    with pytest.raises(fjr.SpecError) as e:
        fjr.sweep(f, tmp_path / "out.csv", progress=False)
    assert isinstance(e.value, ValueError)
    assert str(e.value) == cli_message(fjr_bin, f)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.yaml"], "a refused spec writes nothing"


def test_dask_local_cluster_equals_the_local_sweep_row_for_row():
    distributed = pytest.importorskip("distributed")
    spec = fjr.SweepSpec.from_dict(mc(1000, duration=0.5))
    local = fjr.sweep(spec, progress=False, threads=2)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, silence_logs=40,
    ) as cluster, distributed.Client(cluster) as client:
        remote = fjr.sweep(spec, client=client, chunk_size=100, progress=False)
        # Each task ran in a worker process, not here.
        assert len(client.scheduler_info()["workers"]) == 2
    assert len(remote) == 1000
    pd.testing.assert_frame_equal(remote, local, check_exact=True)


def test_a_dask_sweep_resumes_a_local_one(tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "r.csv"
    assert fjr.sweep(mc(300, duration=0.5), out, stop_after=120, progress=False) is None
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, silence_logs=40,
    ) as cluster, distributed.Client(cluster) as client:
        df = fjr.sweep(mc(300, duration=0.5), out, client=client, chunk_size=50, progress=False)
    pd.testing.assert_frame_equal(df, fjr.sweep(mc(300, duration=0.5), progress=False), check_exact=True)
