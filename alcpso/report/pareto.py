"""Figures and tables of the time-jerk Pareto front (notebook 11_pareto); the runs they draw come from
``alcpso.pareto.compare``.

The fronts are drawn in the plane the indicators measure: total time against log jerk integral.
matplotlib and pandas are imported inside the functions (``import alcpso`` stays light).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..pareto import (
    nondominated,
)


def paper_points():
    """The paper's Table 2 as (K_T, Σh, jerk integral) rows: its five points of the trade-off."""
    import pandas as pd

    from ..task import paper
    from .tables import kt_value

    t = paper.table(2)
    cols = [c for c in t.columns if c.startswith("kt_")]
    return pd.DataFrame({"k_t": [kt_value(c) for c in cols], "total_time": t.loc["sum_h", cols].to_numpy(float),
                         "jerk_integral": t.loc["jerk_integral", cols].to_numpy(float)})


def weighted_gaps(front_df, factor: float = 2.0):
    """Where the weighted sum leaves the front bare: stretches of total time between consecutive
    distinct weighted points wider than ``factor`` times the even spacing (T_m − T_min) / (N − 1),
    with the epsilon points that fill them. A row per gap: from, to (s), width (s), epsilon points.
    """
    import pandas as pd

    ok = front_df[front_df["feasible"].astype(bool)]
    w = nondominated(ok[ok["scheme"] == "weighted"])
    eps = ok[ok["scheme"] == "epsilon"]
    t = np.sort(w["total_time"].to_numpy(float))
    span = ok["total_time"].max() - ok["total_time"].min()
    count = max(int((ok["scheme"] == "weighted").sum()), 2)
    step = span / (count - 1)
    rows = []
    for a, b in zip(t[:-1], t[1:]):
        if b - a > factor * step:
            inside = int(((eps["total_time"] > a) & (eps["total_time"] < b)).sum())
            rows.append({"from (s)": a, "to (s)": b, "width (s)": b - a, "epsilon points inside": inside})
    return pd.DataFrame(rows, columns=["from (s)", "to (s)", "width (s)", "epsilon points inside"])


def front_figure(result: Mapping[str, Any], title: str | None = None, paper=None, gaps=None):
    """Log jerk integral against total time: our weighted and epsilon points, the NSGA-II fronts, the
    paper's points (``paper``: a frame of ``paper_points``) and the weighted sum's gaps shaded."""
    from .figures import pyplot

    plt = pyplot()
    df = result["front"]
    ok = df[df["feasible"].astype(bool)]
    fig, ax = plt.subplots(figsize=(9, 5.5), constrained_layout=True)
    if gaps is not None:
        for i, g in enumerate(gaps.itertuples(index=False)):
            ax.axvspan(g[0], g[1], color="C1", alpha=0.08, label="gap of the weighted sum" if i == 0 else None)
    best_t, best_j = result["best_known"]
    ax.plot(best_t, best_j, color="0.75", lw=3, zorder=0, label="best-known front")
    markers = {1: "^", 10: "v"}
    for f, r in result["nsga"].items():
        ax.plot(r["total_time"], r["jerk_integral"], markers.get(f, "d"), ms=4, mfc="none",
                color="C2" if f == 1 else "C4", label=f"NSGA-II, {f}x our evaluations ({len(r['total_time'])} points)")
    e, w = ok[ok["scheme"] == "epsilon"], ok[ok["scheme"] == "weighted"]
    ax.plot(e["total_time"], e["jerk_integral"], ".", color="C0", ms=7, label=f"epsilon-constraint ({len(e)})")
    ax.plot(w["total_time"], w["jerk_integral"], "o", mfc="none", color="C3", ms=7,
            label=f"weighted sum, K_T in [0, 1] ({len(w)})")
    if paper is not None:
        ax.plot(paper["total_time"], paper["jerk_integral"], "kx", ms=9, mew=2, label="paper, Table 2")
        for r in paper.itertuples():
            ax.annotate(f"K_T={r.k_t:g}", (r.total_time, r.jerk_integral), textcoords="offset points",
                        xytext=(6, 4), fontsize=8)
    ax.set_yscale("log")
    ax.set_xlabel("total time Σh (s)")
    ax.set_ylabel("jerk integral")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    return fig


def pick_cycle_times(front_df, fractions=(0.1, 0.4, 1.0)):
    """The epsilon points nearest to T_min + fraction (T_m − T_min), one row each (a DataFrame)."""
    e = front_df[(front_df["scheme"] == "epsilon") & front_df["feasible"].astype(bool)]
    t_lo, t_hi = e["tau"].min(), e["tau"].max()
    rows = [int((e["tau"] - (t_lo + f * (t_hi - t_lo))).abs().idxmin()) for f in fractions]
    return e.loc[rows]


def trajectories_figure(problem, rows, samples: int = 1501, title: str | None = None):
    """Velocity, acceleration and jerk of every joint for each chosen front point (a row each), the
    limits dashed: how the trajectory changes with the cycle time."""
    from .figures import ORDER_LABELS, pyplot

    plt = pyplot()
    rows = list(rows.itertuples()) if hasattr(rows, "itertuples") else list(rows)
    fig, axes = plt.subplots(len(rows), 3, figsize=(12, 2.8 * len(rows)), constrained_layout=True, squeeze=False)
    lim = problem.limits
    bounds = (lim.velocity_deg_s, lim.acceleration_deg_s2, lim.jerk_deg_s3)
    for r, row in enumerate(rows):
        traj = problem.trajectory(np.asarray(row.h, float))
        t = np.linspace(0.0, traj.duration, samples)
        for c, order in enumerate((1, 2, 3)):
            ax = axes[r, c]
            if order < 3:
                y = traj(t, order)
                for j in range(traj.joints):
                    ax.plot(t, y[:, j], color=f"C{j}", lw=1.2, label=f"joint {j + 1}")
            else:
                knots = traj.knot_times
                jerk = traj(knots[:-1], 3)
                for j in range(traj.joints):
                    ax.step(knots, np.r_[jerk[:, j], jerk[-1, j]], where="post", color=f"C{j}", lw=1.2)
            b = np.asarray(bounds[c], float)
            for j in range(traj.joints):
                for s in (1, -1):
                    ax.axhline(s * b[j], color=f"C{j}" if not np.allclose(b, b[0]) else "k", ls="--", lw=0.7)
            ax.set_ylabel(ORDER_LABELS[order], fontsize=8)
            ax.grid(alpha=0.3)
            if c == 0:
                ax.set_title(f"Σh = {row.total_time:.2f} s, jerk integral {row.jerk_integral:.4g}", fontsize=9,
                             loc="left")
        if r == 0:
            axes[0, 0].legend(fontsize=7, ncol=2)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    if title:
        fig.suptitle(title)
    return fig
