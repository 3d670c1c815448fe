"""The figures that the notebooks share (matplotlib, imported inside the functions): the paper's
Figures 1-5, convergence, gaps to the best-known optimum and the robustness study. A figure looks
the same wherever it is made; ``save_figure`` writes it whole."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .tables import gap_percent

# The paper's figures of optimised trajectories, by K_T (Figures 3, 4 and 5).
PAPER_FIGURES = {1.0: 3, 0.5: 4, 0.0: 5}


ORDER_LABELS = ("Position (deg)", "Velocity (deg/s)", "Acceleration (deg/s²)", "Jerk (deg/s³)")


def gap_figure(summary: Mapping[str, Any]):
    """Gap to the best-known optimum per weighting, the paper's (when the table has it) beside ours,
    one panel per table; None when there is no table to plot."""
    titles = {"summary_table2": "Table 2: ALCPSO", "summary_table3": "Table 3: interior penalty",
              "summary_table4": "Table 4: SQP"}
    tables = [(name, df) for name, df in summary.items() if name in titles]
    if not tables:
        return None
    plt = pyplot()
    fig, axes = plt.subplots(1, len(tables), figsize=(4.4 * len(tables), 3.6), constrained_layout=True,
                             squeeze=False)
    for ax, (name, df) in zip(axes[0], tables):
        x = np.arange(len(df))
        if "gap paper %" in df:
            ax.bar(x - 0.2, df["gap paper %"].to_numpy(float), 0.4, label="paper")
            ax.bar(x + 0.2, df["gap ours %"].to_numpy(float), 0.4, label="ours")
        else:
            ax.bar(x, df["gap ours %"].to_numpy(float), 0.4, label="ours")
        ax.set_xticks(x, [f"{k:g}" for k in df.index])
        ax.set_xlabel("K_T")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_title(titles[name], fontsize=10)
        ax.set_ylabel("gap to best-known f (%)")
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=8)
    return fig


def robustness_figure(runs, best_known: Mapping[float, float], paper: Mapping[str, Mapping[float, float]] | None = None,
                      floor: float = 1e-7):
    """Gap to the best-known f of every feasible run (alcpso.study's frame), a box and its points per
    weighting and method, on a log scale; the paper's gap for that method as a black bar.

    Gaps at or below ``floor`` are drawn on the floor and counted under the box (with how many are
    negative: runs that beat the best-known), so that the log scale hides nothing; infeasible runs
    are counted there too.
    """
    plt = pyplot()
    paper = paper or {}
    methods = list(dict.fromkeys(runs["method"]))
    k_ts = sorted(set(runs["k_t"]), reverse=True)
    width = 0.8 / max(len(methods), 1)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.1 * len(k_ts) * len(methods)), 4.4), constrained_layout=True)
    rng = np.random.default_rng(0)                       # jitter only; fixed so the figure is reproducible
    marked = False
    for i, k in enumerate(k_ts):
        for j, method in enumerate(methods):
            x = i + (j - (len(methods) - 1) / 2) * width
            g = runs[(runs["method"] == method) & (runs["k_t"] == k)]
            ok = g[g["feasible"].astype(bool)]
            gap = np.array([gap_percent(f, best_known.get(k, math.nan)) for f in ok["objective"]])
            shown = np.maximum(gap, floor)
            color = f"C{j}"
            if len(shown):
                ax.boxplot(shown, positions=[x], widths=0.7 * width, showfliers=False, manage_ticks=False,
                           medianprops={"color": color}, boxprops={"color": color},
                           whiskerprops={"color": color}, capprops={"color": color})
                ax.plot(x + rng.uniform(-0.25, 0.25, len(shown)) * width, shown, "o", ms=3, alpha=0.5,
                        color=color, label=method if i == 0 else None)
            f_paper = paper.get(method, {}).get(k)
            if f_paper is not None:
                ax.plot([x - 0.4 * width, x + 0.4 * width], [max(gap_percent(f_paper, best_known.get(k, math.nan)),
                                                                 floor)] * 2,
                        color="k", lw=2.5, label=None if marked else "paper's run (Table 2 / 3)")
                marked = True
            notes = []
            if (low := int((gap <= floor).sum())):
                below = int((gap < 0).sum())
                notes.append(f"{low} ≤ floor" + (f"\n({below} below\nbest-known)" if below else ""))
            if (bad := len(g) - len(ok)):
                notes.append(f"{bad} infeasible")
            if notes:
                ax.annotate("\n".join(notes), (x, floor), textcoords="offset points", xytext=(0, -4),
                            ha="center", va="top", fontsize=7)
    ax.set_yscale("log")
    ax.set_ylim(bottom=floor / 100)                      # room under the floor for the counts
    ax.axhline(floor, color="0.6", lw=0.8, ls=":")
    ax.set_xticks(range(len(k_ts)), [f"{k:g}" for k in k_ts])
    ax.set_xlim(-0.6, len(k_ts) - 0.4)
    ax.set_xlabel("K_T")
    ax.set_ylabel("gap to best-known f (%)")
    ax.grid(alpha=0.3, axis="y", which="major")
    n = runs.groupby(["method", "k_t"]).size()
    ax.set_title(f"{int(n.max()) if len(n) else 0} seeds per weighting and method; "
                 f"gaps ≤ {floor:g} % drawn on the dotted floor", fontsize=10)
    handles, labels = ax.get_legend_handles_labels()
    order = sorted(range(len(labels)), key=lambda i: labels[i].startswith("paper"))   # the paper's bar last
    ax.legend([handles[i] for i in order], [labels[i] for i in order], fontsize=8, loc="lower left")
    return fig


def pyplot():
    """pyplot, on the non-interactive Agg backend unless a notebook or the caller chose one."""
    import sys

    import matplotlib

    if "matplotlib.pyplot" not in sys.modules and not _in_notebook():
        matplotlib.use("agg")
    import matplotlib.pyplot as plt

    return plt


def _in_notebook() -> bool:
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    return get_ipython() is not None


def trajectory_figure(trajectory, limits, title: str | None = None, samples: int = 2001):
    """Paper Figure 2 layout: position, velocity, acceleration and jerk of every joint against time,
    the limits as dashed lines, the knots as dotted verticals (virtual knots hollow on the position).

    The jerk is drawn as steps because it is constant on each interval of a cubic spline.
    """
    plt = pyplot()
    t = np.linspace(0.0, trajectory.duration, samples)
    knots = trajectory.knot_times
    n_joints = trajectory.joints
    colors = [f"C{j}" for j in range(n_joints)]
    bounds = (None, limits.velocity_deg_s, limits.acceleration_deg_s2, limits.jerk_deg_s3)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True, constrained_layout=True)
    for order, ax in enumerate(axes.flat):
        if order < 3:
            y = trajectory(t, order)
            for j in range(n_joints):
                ax.plot(t, y[:, j], color=colors[j], label=f"joint {j + 1}")
        else:
            jerk = trajectory(knots[:-1], 3)
            for j in range(n_joints):
                ax.step(knots, np.r_[jerk[:, j], jerk[-1, j]], where="post", color=colors[j],
                        label=f"joint {j + 1}")
        if bounds[order] is not None:
            b = np.asarray(bounds[order], float)
            if np.allclose(b, b[0]):
                for s in (1, -1):
                    ax.axhline(s * b[0], color="k", ls="--", lw=0.9, label="limit" if s == 1 else None)
            else:
                for j in range(n_joints):
                    for s in (1, -1):
                        ax.axhline(s * b[j], color=colors[j], ls="--", lw=0.9,
                                   label=f"limit {j + 1}" if s == 1 else None)
        for tk in knots:
            ax.axvline(tk, color="0.85", lw=0.6, zorder=0)
        ax.set_ylabel(ORDER_LABELS[order])
        ax.grid(alpha=0.3)
    ax0 = axes.flat[0]
    virtual = {1, len(knots) - 2}
    for j in range(n_joints):
        q = trajectory.knot_positions[j]
        real = [i for i in range(len(knots)) if i not in virtual]
        ax0.plot(knots[real], q[real], "o", color=colors[j], ms=4)
        ax0.plot(knots[sorted(virtual)], q[sorted(virtual)], "o", mfc="none", color=colors[j], ms=5)
    axes.flat[0].legend(loc="best", fontsize=8)
    axes.flat[1].legend(loc="best", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    if title:
        fig.suptitle(title)
    return fig


def arm_figure(arm, start_deg, path, plan_q_deg, trace_q_deg=None, paper_q_deg=None, title: str | None = None):
    """Paper Figure 1, for any arm and path: the arm at its start configuration, the desired path, the
    plan points, and the tip's path that the inverse kinematics traces (the arm ghosted at each plan
    point); in 3D for a spatial arm."""
    plt = pyplot()
    spatial = arm.dimension == 3
    fig = plt.figure(figsize=(9, 4.8) if not spatial else (8, 7), constrained_layout=True)
    ax = fig.add_subplot(1, 1, 1, projection="3d" if spatial else None)
    desired = path.dense(721)
    ax.plot(*desired.T, color="0.6", lw=4, alpha=0.5, label="desired path")
    plan_q = np.deg2rad(np.asarray(plan_q_deg, float))           # (points, joints)
    for q in plan_q[1:-1]:
        ax.plot(*arm.joint_positions(q).T, "-", color="C0", alpha=0.2, lw=1.5)
    if trace_q_deg is not None:
        ax.plot(*arm.forward(np.deg2rad(np.asarray(trace_q_deg, float))).T, color="C3", lw=1.2,
                label="end effector (IK)")
    ax.plot(*arm.forward(plan_q).T, "o", color="C1", ms=6, label="plan points (ours)", zorder=5)
    if paper_q_deg is not None:
        ax.plot(*arm.forward(np.deg2rad(np.asarray(paper_q_deg, float))).T, "x", color="k", ms=7,
                label="plan points (paper, Table 1)", zorder=6)
    pts = arm.joint_positions(np.deg2rad(np.asarray(start_deg, float)))
    ax.plot(*pts.T, "-o", color="C0", lw=3, ms=7, label="arm at the start")
    if spatial:
        ax.set_zlabel("z (mm)")
        everything = np.vstack([desired, pts])
        lo, hi = everything.min(0), everything.max(0)
        half = 0.55 * float((hi - lo).max())
        for set_lim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), (lo + hi) / 2):
            set_lim(c - half, c + half)
    else:
        for k, (x, y) in enumerate(pts[:-1]):
            ax.annotate(f"q{k + 1}", (x, y), textcoords="offset points", xytext=(6, -14), fontsize=9)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(loc="upper left", fontsize=8)
    if title:
        ax.set_title(title)
    return fig


def convergence_figure(result, title: str | None = None):
    """Convergence from Result.history: per iteration, the best particle's f (and penalised value) and
    its max violation, log scales; faint verticals where ALCPSO starts a fresh swarm."""
    plt = pyplot()
    h = result.history
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    it = np.arange(1, len(h.best_objective) + 1)
    ax1.semilogy(it, h.best_objective, label="best objective f")
    if len(h.best_penalised) == len(it) and len(it):
        ax1.semilogy(it, h.best_penalised, ls="--", label="best penalised value")
    ax1.axhline(result.objective, color="k", lw=0.8, ls=":", label=f"final f = {result.objective:.5g}")
    generations = len(h.multipliers)
    if generations > 1 and len(it) % generations == 0:        # ALCPSO: k_max iterations per generation
        for start in range(0, len(it), len(it) // generations)[1:]:
            for ax in (ax1, ax2):
                ax.axvline(start + 0.5, color="0.8", lw=0.6, zorder=0)
    ax1.set_ylabel("objective")
    ax1.legend(fontsize=8)
    ax1.grid(alpha=0.3)
    if len(h.max_violation):
        ax2.semilogy(it, np.maximum(h.max_violation, 1e-10), color="C3", label="max violation (0 drawn at 1e-10)")
    ax2.axhline(1e-4, color="k", lw=0.8, ls="--", label="feasibility tolerance 1e-4")
    ax2.set_ylabel("max violation")
    ax2.set_xlabel("iteration")
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    return fig


def save_figure(fig, path: str | Path, dpi: int = 120) -> Path:
    """PNG written whole (temp file, then rename); the figure stays open for the notebook to show."""
    from ..base.outputs import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    return path
