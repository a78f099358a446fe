#!/usr/bin/env python3
"""Robustness maps of the paper's robot, as a Jupyter user would draw them (each block is a
notebook cell): two grid sweeps with fjr.sweep (every core, resumable), drawn with
fjr.plot.robustness_map, the gain checker's region on top. Writes docs/img/robustness_*.png.

    pip install '.[plot]'  &&  python examples/robustness_maps.py [--out-dir docs/img]
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import fjr  # noqa: E402
from fjr.plot import robustness_map  # noqa: E402
from fjr.sweep import read_results  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ap = argparse.ArgumentParser()
ap.add_argument("--out-dir", default=str(ROOT / "docs" / "img"))
ap.add_argument("--results", default=str(ROOT / "target" / "maps"), help="where the sweeps' CSVs go (resumable)")
a = ap.parse_args()
Path(a.results).mkdir(parents=True, exist_ok=True)

# %% One run first: the paper's scenario, and what the checker says about its gains.
paper = fjr.Params.from_files([ROOT / "config" / "paper.yaml"])
run = fjr.simulate(paper)
print(run, "settling:", run.metrics["settling_time"], "final ‖e‖:", run.metrics["final_error_norm"])
print(fjr.check_gains(paper))

# %% Map 1: joint stiffness K (plant and controller together, ±50 %) × λ_θ.
maps = [
    ("stiffness_lambda", "all:model.stiffness", "controller:gains.lambda_theta",
     "K (× the paper's 100 N·m/rad, plant and controller) × λ_θ — paper's 12 s scenario"),
    ("mass_ratio", "plant:model.link_mass[1]", "controller:gains.lambda_theta",
     "link-2 mass m₂ (× the paper's 2 kg; the controller is not told) × λ_θ — paper's 12 s scenario"),
]
for name, x, y, title in maps:
    out = Path(a.results) / f"{name}.csv"
    # A finished result is read back; an interrupted one resumes.
    df = read_results(out) if out.exists() else fjr.sweep(ROOT / "examples" / "sweeps" / f"{name}.yaml", out)
    fig, ax = plt.subplots(figsize=(8, 6.2))
    robustness_map(df, x, y, ax=ax, logy=True, title=title)
    ax.plot([1.0], [paper["controller:gains.lambda_theta"]], marker="*", color="red", markersize=14,
            markeredgecolor="white", linestyle="none", zorder=7)
    fig.savefig(Path(a.out_dir) / f"robustness_{name}.png", dpi=110, bbox_inches="tight")
    print(f"{name}: {len(df)} runs, {int(df['settled'].sum())} settled, "
          f"{int(df['conditions_all'].sum())} with all 6 conditions")
