"""Notebook 13_tolerance: what a tolerance D on the path costs, drawn and tabled.

``alcpso.study.tolerance_study`` refines every task to every D with plan points placed adaptively and
equally spaced; here its table becomes the side-by-side count of plan points and the figures: plan
points, total time and solve time against D, and the tip paths with the plan points at the smallest D.
"""

from __future__ import annotations

import numpy as np

from .figures import pyplot

COLUMNS = ("plan points", "total time [s]", "solve wall [s]")


def _levels(table, level: str) -> list:
    return list(dict.fromkeys(table.index.get_level_values(level)))


def placement_table(table):
    """The plan points of each placement side by side, with their ratio: how many points the adaptive
    placement saves at each task and tolerance.

    Parameters
    ----------
    table : pandas.DataFrame
        A ``tolerance_study`` table with both placements, ``adaptive`` and ``uniform``.

    Returns
    -------
    pandas.DataFrame
        Indexed by task and D, columns ``adaptive``, ``uniform`` and ``adaptive / uniform``.

    Examples
    --------
    >>> import pandas as pd
    >>> t = pd.DataFrame({"task": ["c", "c"], "D [mm]": [0.1, 0.1], "placement": ["adaptive", "uniform"],
    ...                   "plan points": [45, 121]}).set_index(["task", "D [mm]", "placement"])
    >>> round(float(placement_table(t).at[("c", 0.1), "adaptive / uniform"]), 3)
    0.372
    """
    side = table["plan points"].unstack("placement")
    side["adaptive / uniform"] = side["adaptive"] / side["uniform"]
    return side


def figure(table):
    """Plan points, total time and solve time against D, one row of panels per task and one line per
    placement, a red cross where D was not met: what tightening the tolerance costs.

    Parameters
    ----------
    table : pandas.DataFrame
        A ``tolerance_study`` table.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    tasks, placements = _levels(table, "task"), _levels(table, "placement")
    fig, axes = plt.subplots(len(tasks), 3, figsize=(13, 3.2 * len(tasks)), squeeze=False)
    for i, name in enumerate(tasks):
        for j, col in enumerate(COLUMNS):
            ax = axes[i, j]
            for placement, style in zip(placements, ("o-", "s--")):
                t = table.xs((name, placement), level=("task", "placement"))
                ax.plot(t.index, t[col], style, label=placement)
                miss = t[~t["met"]]
                ax.plot(miss.index, miss[col], "rx", ms=10, label=None if miss.empty else f"{placement}: not met")
            ax.set_xscale("log")
            ax.invert_xaxis()
            ax.set_xlabel("D [mm]")
            ax.set_ylabel(col)
            ax.set_title(name, fontsize=9)
            ax.grid(alpha=0.3)
        axes[i, 0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def paths_figure(envs, runs, D: float, placements=("adaptive", "uniform")):
    """For each task at tolerance D: the desired path, the tool's path and the plan points of each
    placement, and below the distance from the path along the trajectory: where the points went.

    Parameters
    ----------
    envs : dict
        Task name -> ``Environment`` (as given to ``tolerance_study``).
    runs : dict
        ``(task, D, placement)`` -> ``Refinement``, the runs of ``tolerance_study``.
    D : float
        The tolerance drawn, mm.
    placements : iterable of str
        The placements drawn (a missing run is left out).

    Returns
    -------
    matplotlib.figure.Figure
        Spatial paths drawn in the two coordinates in which they spread most.
    """
    from ..task import waypoints

    plt = pyplot()
    fig, axes = plt.subplots(2, len(envs), figsize=(5 * len(envs), 8), squeeze=False)
    for i, (name, base) in enumerate(envs.items()):
        arm, curve = waypoints.task_of(base)
        desired = curve.dense(2000)
        axes2 = np.argsort(-np.ptp(desired, axis=0))[:2] if desired.shape[1] == 3 else np.array([0, 1])
        ax = axes[0, i]
        ax.plot(*desired[:, axes2].T, color="0.7", lw=4, label="desired")
        for placement, marker in zip(placements, ("o", "s")):
            r = runs.get((name, D, placement))
            if r is None:
                continue
            if placement == "adaptive":
                ax.plot(*r.deviation.tip_mm[:, axes2].T, "b-", lw=0.8, label="tool (adaptive)")
            tips = arm.forward(np.deg2rad(r.problem.waypoints.T))
            ax.plot(*tips[:, axes2].T, marker, ms=4, mfc="none", label=f"{placement}: {r.plan_points} plan points")
            axes[1, i].semilogy(r.deviation.times, np.maximum(r.deviation.distance_mm, 1e-6), lw=0.8, label=placement)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{name}, D = {D:g} mm", fontsize=9)
        ax.legend(fontsize=7)
        axes[1, i].axhline(D, ls="--", color="k", lw=0.8)
        axes[1, i].set_xlabel("t [s]")
        axes[1, i].set_ylabel("distance from the path [mm]")
        axes[1, i].legend(fontsize=7)
    fig.tight_layout()
    return fig
