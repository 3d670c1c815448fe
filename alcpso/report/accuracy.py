"""Path accuracy against the number of plan points: the table and figures of notebook 09_path_accuracy.

The optimiser only sees the plan points; more of them pin the joint-space spline closer to the path
but add intervals whose limits must all hold. ``alcpso.study.plan_point_sweep`` solves the same task
at several counts of plan points; ``marginal`` and the figures here say what each extra one buys.
"""

from __future__ import annotations

import numpy as np

from .figures import pyplot


def marginal(table):
    """What each extra plan point buys between consecutive counts: the change of max and RMS
    deviation and of total time, divided by the number of points added.

    Parameters
    ----------
    table : pandas.DataFrame
        A ``sweep`` table (indexed by plan points).

    Returns
    -------
    pandas.DataFrame
        One row per pair of consecutive counts (index ``from``, ``to``).

    Examples
    --------
    >>> import pandas as pd
    >>> t = pd.DataFrame({"max deviation [mm]": [40.0, 10.0], "rms deviation [mm]": [20.0, 4.0],
    ...                   "total time [s]": [26.0, 25.0]}, index=[7, 13])
    >>> float(marginal(t).loc[(7, 13), "max deviation [mm] per point"])
    -5.0
    """
    import pandas as pd

    n = table.index.to_numpy()
    out = []

    def per_point(column, a, b):
        return (table.at[b, column] - table.at[a, column]) / (b - a)

    for a, b in zip(n[:-1], n[1:]):
        out.append({"from": a, "to": b,
                    "max deviation [mm] per point": per_point("max deviation [mm]", a, b),
                    "rms deviation [mm] per point": per_point("rms deviation [mm]", a, b),
                    "total time [s] per point": per_point("total time [s]", a, b),
                    "max deviation ratio": table.at[b, "max deviation [mm]"] / table.at[a, "max deviation [mm]"]})
    return pd.DataFrame(out).set_index(["from", "to"])


def paths_figure(runs, title: str | None = None):
    """The desired path and the executed tip path at each plan-point count, drawn over each other
    (in 3D for a spatial arm), with the plan points of the largest count; beside it the deviation
    magnified along the path, which at full scale no eye could see."""
    from ..task import waypoints

    plt = pyplot()
    counts = sorted(runs)
    first = runs[counts[0]]
    arm, path = waypoints.task_of(first["env"])
    spatial = arm.dimension == 3
    fig = plt.figure(figsize=(12, 5), constrained_layout=True)
    ax = fig.add_subplot(1, 2, 1, projection="3d" if spatial else None)
    desired = path.dense(721)
    ax.plot(*desired.T, color="0.55", lw=4, alpha=0.5, label="desired path")
    for i, n in enumerate(counts):
        tip = runs[n]["deviation"].tip_mm
        ax.plot(*tip.T, color=f"C{i}", lw=1.2, label=f"executed, {n} plan points")
    n = counts[0]
    plan = arm.forward(np.deg2rad(np.asarray(runs[n]["trajectory"].knot_positions).T))
    keep = [k for k in range(len(plan)) if k not in (1, len(plan) - 2)]
    ax.plot(*plan[keep].T, "o", color="C0", ms=5, label=f"plan points ({n})")
    if not spatial:
        ax.set_aspect("equal")
    else:
        ax.set_zlabel("z (mm)")
        lo, hi = desired.min(0), desired.max(0)
        half = 0.6 * float((hi - lo).max())
        for set_lim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), (lo + hi) / 2):
            set_lim(c - half, c + half)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(fontsize=8, loc="best")
    ax2 = fig.add_subplot(1, 2, 2)
    for i, n in enumerate(counts):
        d = runs[n]["deviation"]
        ax2.semilogy(d.times / d.times[-1], np.maximum(d.distance_mm, 1e-6), color=f"C{i}", lw=1,
                     label=f"{n} plan points: max {d.max_mm:.3g} mm")
    ax2.set_xlabel("t / total time")
    ax2.set_ylabel("distance from the path (mm)")
    ax2.set_ylim(bottom=1e-4)
    ax2.grid(alpha=0.3, which="both")
    ax2.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def summary_figure(tables, title: str | None = None):
    """Max and RMS deviation (log-log) and total time against the number of plan points, one line
    per task: ``tables`` maps a task's name to its ``sweep`` table."""
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for i, (name, t) in enumerate(tables.items()):
        n = t.index.to_numpy()
        ax1.loglog(n, t["max deviation [mm]"], "o-", color=f"C{i}", label=f"{name}: max")
        ax1.loglog(n, t["rms deviation [mm]"], "s--", color=f"C{i}", alpha=0.7, label=f"{name}: RMS")
        ax2.plot(n, t["total time [s]"] / t["total time [s]"].iloc[0], "o-", color=f"C{i}", label=name)
    ax1.set_xlabel("plan points")
    ax1.set_ylabel("deviation from the path (mm)")
    ax1.grid(alpha=0.3, which="both")
    ax1.legend(fontsize=8)
    ax2.set_xlabel("plan points")
    ax2.set_ylabel("total time / total time at the fewest points")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig
