"""Notebook 14_scaling: the wall time against the number of intervals, drawn (the runs are
``alcpso.study.scaling_study``)."""

from __future__ import annotations

from .figures import pyplot


def figure(table, k_t: float):
    """The wall time of every solver and task against n on log-log axes, where a slope of 1 is linear
    growth and 3 is cubic: which formulation stays usable on long paths.

    Parameters
    ----------
    table : pandas.DataFrame
        A ``scaling_study`` table.
    k_t : float
        The weighting solved (for the title).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for (name, solver), t in table.groupby(["task", "solver"], sort=False):
        ax.loglog(t["n"], t["wall [s]"], "o-" if name != "path" else "s--", label=f"{solver}, {name}")
    ax.set_xlabel("intervals n")
    ax.set_ylabel("wall time, build and solve [s]")
    ax.set_title(f"time-jerk problem, K_T = {k_t:g}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return fig
