"""Robustness maps: a 2-D slice of a sweep drawn as a heat map (colour: the 2 % settling time of
the slower joint; runs that never settle or diverge marked apart), with the gain checker's region
overlaid — where the paper's sufficient conditions Eqs.(46), (47), (57) hold — so the proof's
region can be read against the region where the loop really settles."""

from __future__ import annotations

from typing import Optional

import numpy as np


def robustness_map(
    df,
    x: str,
    y: str,
    *,
    ax=None,
    title: Optional[str] = None,
    logx: bool = False,
    logy: bool = False,
    conditions: Optional[list] = None,
):
    """Draws the slice (x, y) of a sweep's table ``df`` (one row per grid point; other axes
    fixed). Colour: the 2 % settling time (s) of the slower joint before the first force event;
    red: never settled into the band before it; dotted: settled, but not back in the band at the
    end of the run (``settled`` false); black: diverged. Overlay: the
    checker's region where *all* conditions hold (solid outline, hatched ``//``) and the
    boundary of each condition in ``conditions`` (default: those that change over the slice),
    dashed and labelled. Returns the matplotlib Axes."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    if ax is None:
        _, ax = plt.subplots(figsize=(7.5, 5.5))
    xs = np.sort(df[x].unique())
    ys = np.sort(df[y].unique())
    if len(df) != len(xs) * len(ys):
        raise ValueError(f"{x} × {y} is not a full grid slice ({len(df)} rows for {len(xs)}×{len(ys)})")
    g = df.set_index([y, x]).sort_index()

    def grid(col, fill=np.nan):
        return g[col].unstack(x).reindex(index=ys, columns=xs).to_numpy(dtype=float)

    settled = grid("settled") > 0.5
    diverged = (g["status"] == "diverged").unstack(x).reindex(index=ys, columns=xs).to_numpy()
    t = np.fmax(grid("settling_time1"), grid("settling_time2"))
    reg = np.isfinite(t) & ~diverged  # settled into the 2 % band before the first force event

    def edges(v, log):
        v = np.asarray(v, dtype=float)
        if len(v) == 1:
            return np.array([v[0] * 0.9, v[0] * 1.1])
        m = np.sqrt(v[:-1] * v[1:]) if log else (v[:-1] + v[1:]) / 2
        first = v[0] ** 2 / m[0] if log else 2 * v[0] - m[0]
        last = v[-1] ** 2 / m[-1] if log else 2 * v[-1] - m[-1]
        return np.concatenate([[first], m, [last]])

    xe, ye = edges(xs, logx), edges(ys, logy)
    one = np.ones_like(t)
    mesh = ax.pcolormesh(xe, ye, np.ma.masked_where(~reg, t), cmap="viridis_r", shading="flat")
    plt.colorbar(mesh, ax=ax, label="2 % settling time of the slower joint [s]")
    never = ~reg & ~diverged
    ax.pcolormesh(xe, ye, np.ma.masked_where(~never, one), cmap=ListedColormap(["#e06666"]), shading="flat")
    ax.pcolormesh(xe, ye, np.ma.masked_where(~diverged, one), cmap=ListedColormap(["black"]), shading="flat")
    # Settled before the push, but not back in the band at the end of the run.
    late = reg & ~settled
    if late.any():
        ax.pcolor(xe, ye, np.ma.masked_where(~late, one), hatch="..", facecolor="none",
                  edgecolor="white", linewidth=0.0, shading="flat", alpha=0.0)
        ax.pcolor(xe, ye, np.ma.masked_where(~late, one), hatch="..", cmap=ListedColormap(["none"]),
                  shading="flat")

    X, Y = np.meshgrid(xs, ys)
    all_hold = grid("conditions_all") > 0.5
    if all_hold.any():
        ax.contourf(X, Y, all_hold.astype(float), levels=[0.5, 1.5], colors="none", hatches=["//"])
        ax.contour(X, Y, all_hold.astype(float), levels=[0.5], colors="white", linewidths=2.5)
    names = {
        "eq46": "Eq.(46)",
        "eq47_omega1": "Eq.(47) ω=1",
        "eq47_omega0": "Eq.(47) ω=0",
        "eq57_line1": "Eq.(57) l.1",
        "eq57_line2": "Eq.(57) l.2",
        "eq57_line3": "Eq.(57) l.3",
    }
    if conditions is None:
        conditions = [c for c in names if 0 < grid(c).sum() < grid(c).size]
    styles = ["--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1)), (0, (1, 1))]
    handles = [
        Patch(facecolor="#e06666", label="never settled into its 2 % band before the push"),
        Patch(facecolor="white", edgecolor="grey", hatch="..", label="settled, but not back in the band at the end"),
        Patch(facecolor="black", label="diverged"),
    ]
    if all_hold.any():
        handles.append(Patch(facecolor="none", edgecolor="white", hatch="//", label="all 6 conditions hold"))
    for c, ls in zip(conditions, styles):
        z = grid(c)
        if 0 < z.sum() < z.size:
            ax.contour(X, Y, z, levels=[0.5], colors="orange", linestyles=[ls], linewidths=1.8)
            handles.append(plt.Line2D([], [], color="orange", linestyle=ls, label=f"{names[c]}: boundary"))
            # Name the side where it holds, at the middle of that side's grid points.
            iy, ix = np.nonzero(z > 0.5)
            k = len(iy) // 2
            ax.annotate(f"{names[c]} holds", (xs[np.sort(ix)[k]], ys[np.sort(iy)[k]]),
                        color="orange", fontsize=8, ha="center", weight="bold", zorder=6)
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    return ax
