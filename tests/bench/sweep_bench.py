#!/usr/bin/env python3
"""Sweep throughput on the 12 s paper scenario (issue 18): runs per second on one core and on
every core, `fjr sweep` (CLI) and `fjr.sweep` (Python), and a Dask LocalCluster sweep against the
local one at the same worker count (chunks of 100), checked equal row for row. Prints a table with
the machine, the date and the load.

    .venv-py/bin/python tests/bench/sweep_bench.py [--runs 1000] [--json out.json]

Needs the package installed (`pip install .`) and target/release/fjr built. Speed is measured
here, never asserted in tests.
"""

import argparse
import datetime
import json
import os
import platform
import subprocess
import tempfile
import time
from pathlib import Path

import pandas as pd

import fjr

ROOT = Path(__file__).resolve().parents[2]


def spec(runs):
    return {
        "base": {"params_files": [str(ROOT / "config" / "paper.yaml")]},
        "duration": 12.0,
        "design": "monte_carlo",
        "samples": runs,
        "seed": 1,
        "parameters": {
            "all:model.stiffness": {"scale": [0.5, 1.5]},
            "controller:gains.k_p": {"scale": [0.5, 1.5]},
        },
    }


def cpu_model():
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "?"


def cpu_seconds():
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def timed(fn):
    c0, t0 = cpu_seconds(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, cpu_seconds() - c0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=1000, help="runs of the Dask comparison (>= 1000 for the issue)")
    ap.add_argument("--core-runs", type=int, default=300, help="runs of each 1-core / all-core measurement")
    ap.add_argument("--json", help="write the figures here too")
    a = ap.parse_args()
    ncpu = os.cpu_count() or 1
    fjr_bin = Path(os.environ.get("FJR_BIN_DIR", ROOT / "target" / "release")) / "fjr"
    load0 = os.getloadavg()
    rows = []

    s = fjr.SweepSpec.from_dict(spec(a.core_runs))
    # Python, local: 1 thread, then every core.
    for threads in (1, ncpu):
        _, wall, cpu = timed(lambda: fjr.sweep(s, threads=threads, progress=False))
        rows.append(("fjr.sweep (Python, local)", threads, a.core_runs, wall, cpu))
    # CLI.
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "spec.json"
        f.write_text(json.dumps(spec(a.core_runs)))
        for threads in (1, ncpu):
            _, wall, cpu = timed(
                lambda: subprocess.run(
                    [str(fjr_bin), "sweep", str(f), "-o", str(Path(d) / f"cli{threads}.csv"), "-j", str(threads)],
                    check=True, capture_output=True,
                )
            )
            rows.append(("fjr sweep (CLI)", threads, a.core_runs, wall, cpu))

    # Dask against local at the same worker count, chunks of 100.
    from distributed import Client, LocalCluster

    big = fjr.SweepSpec.from_dict(spec(a.runs))
    local, lwall, lcpu = timed(lambda: fjr.sweep(big, threads=ncpu, chunk_size=100, progress=False))
    rows.append(("fjr.sweep local, chunks of 100", ncpu, a.runs, lwall, lcpu))
    with LocalCluster(n_workers=ncpu, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=40) as cluster, Client(cluster) as client:
        client.run(lambda: __import__("fjr"))  # workers import fjr before the clock starts
        remote, dwall, _ = timed(lambda: fjr.sweep(big, client=client, chunk_size=100, progress=False))
    rows.append(("fjr.sweep on Dask LocalCluster, chunks of 100", ncpu, a.runs, dwall, float("nan")))
    pd.testing.assert_frame_equal(remote, local, check_exact=True)
    load1 = os.getloadavg()

    date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    print(f"machine: {ncpu} CPUs ({cpu_model()}), {platform.system()} {platform.release()}; {date}")
    print(f"load average before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    print("scenario: config/paper.yaml, 12 s (12 000 periods), Monte Carlo over K (both nodes) and k_p")
    print()
    print(f"| {'what':<46} | workers | runs | wall s | runs/s | runs/s/worker | CPU ms/run |")
    print(f"|{'-' * 48}|---------|------|--------|--------|---------------|------------|")
    one = {}
    for what, w, n, wall, cpu in rows:
        rate = n / wall
        if w == 1:
            one[what] = rate
        print(f"| {what:<46} | {w:>7} | {n:>4} | {wall:>6.2f} | {rate:>6.1f} | {rate / w:>13.1f} | {cpu * 1e3 / n if cpu == cpu else float('nan'):>10.2f} |")
    print()
    for what in one:
        multi = [r for r in rows if r[0] == what and r[1] == ncpu][0]
        print(f"{what}: {ncpu} workers = {multi[2] / multi[3] / one[what]:.2f}× one")
    overhead = dwall / lwall - 1.0
    print(f"Dask LocalCluster vs local sweep, {a.runs} runs, chunks of 100: {100 * overhead:+.1f} % wall time; rows equal row for row")
    if a.json:
        Path(a.json).write_text(json.dumps({
            "date": date, "cpus": ncpu, "cpu_model": cpu_model(), "load_before": load0, "load_after": load1,
            "rows": [dict(zip(["what", "workers", "runs", "wall_s", "cpu_s"], r)) for r in rows],
            "dask_overhead": overhead,
        }, indent=2))


if __name__ == "__main__":
    main()
