"""Figures and tables of the time-jerk Pareto front (notebook 11_pareto), and ``compare``: ours
against NSGA-II on several tasks, with the indicators' table (notebook 11 and benchmarks/pareto.py).

The fronts are drawn in the plane the indicators measure: total time against log jerk integral.
matplotlib and pandas are imported inside the functions (``import alcpso`` stays light).
"""

from __future__ import annotations

import builtins
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..base.errors import InputError
from ..base.progress import reporter
from ..pareto import (
    DEFAULT_POINTS,
    PARETO_EXTRA,
    anchors,
    best_known_front,
    front,
    nondominated,
    nsga2,
    quality,
    require_pymoo,
    resolve,
)
from ..schema import Environment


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


def compare(tasks: Mapping[str, Environment], points: int = DEFAULT_POINTS, method: str = "sqp",
            nsga_factors=(1,), best_points: int | None = None, map: Callable = builtins.map,
            seed: int | None = None, pop_size: int = 100,
            progress: Callable[[str], None] | None = None) -> dict[str, dict[str, Any]]:
    """Per task: our front, NSGA-II at ``nsga_factors`` times its evaluations, and their quality.

    Our fronts run one task after the other (each spread over ``map``); then every NSGA-II run of every
    task goes through ``map`` at once (each run is one call). The best-known front is the
    non-dominated union of everything computed for the task, and of a denser epsilon front of
    ``best_points`` points when given (so that our front is measured against more than its own
    points; the quality table shows it too, without the anchors in its evaluations). Returns
    {task: dict} with ``front`` (all our points, a DataFrame), ``dense`` (or None), ``nsga``
    ({factor: record of ``nsga2``}), ``evaluations`` (ours: points and anchors), ``best_known``
    (T, J) and ``quality`` (``quality``'s table).

    Examples
    --------
    >>> import alcpso
    >>> out = compare({"paper": alcpso.load()}, points=3, nsga_factors=(), map=map)
    >>> list(out["paper"]["quality"].index)
    ['ours']
    """
    say = reporter(progress, __name__)
    out: dict[str, dict[str, Any]] = {}
    for name, env in tasks.items():
        s = env.seeds.default if seed is None else int(seed)
        a = anchors(env, map, s)
        df = front(env, points, method, map, s, progress=say, anchor_records=a)
        dense = None
        if best_points:
            dense = front(env, best_points, "sqp", map, s, schemes=["epsilon"], progress=say,
                          anchor_records=a)
        out[name] = {"front": df, "dense": dense, "nsga": {}, "seed": s,
                     "evaluations": int(df["nfev"].sum()) + df.attrs["anchor_nfev"]}
    factors = [int(f) for f in nsga_factors]
    if factors:
        try:
            require_pymoo()
        except InputError:
            say(f"pareto  {PARETO_EXTRA}; NSGA-II is left out")
            factors = []
    if factors:
        jobs = [(name, f) for name in tasks for f in factors]
        t0 = time.perf_counter()
        runs = resolve(map(nsga2, [tasks[n] for n, _ in jobs], [f * out[n]["evaluations"] for n, f in jobs],
                            [out[n]["seed"] for n, _ in jobs], [pop_size] * len(jobs)))
        for (name, f), r in zip(jobs, runs):
            out[name]["nsga"][f] = r
        say(f"pareto  {len(jobs)} NSGA-II runs ({', '.join(f'{f}x' for f in factors)} our evaluations): "
            f"{time.perf_counter() - t0:.1f} s")
    for r in out.values():
        ours = nondominated(r["front"])
        fronts = {"ours": (ours["total_time"].to_numpy(), ours["jerk_integral"].to_numpy())}
        counts = {"ours": r["evaluations"]}
        for f, run in r["nsga"].items():
            fronts[f"NSGA-II {f}x"] = (np.array(run["total_time"]), np.array(run["jerk_integral"]))
            counts[f"NSGA-II {f}x"] = run["nfev"]
        if r["dense"] is not None:
            d = nondominated(r["dense"])
            label = f"ours, {len(r['dense'])} epsilon points"
            fronts[label] = (d["total_time"].to_numpy(), d["jerk_integral"].to_numpy())
            counts[label] = int(r["dense"]["nfev"].sum())
        pool = list(fronts.values())
        r["best_known"] = best_known_front(*pool)
        r["quality"] = None
        try:
            r["quality"] = quality(fronts, r["best_known"], counts)
        except InputError:
            say(f"pareto  no hypervolume or IGD: {PARETO_EXTRA}")
    return out
