"""What a tolerance on the path costs: every task refined to every tolerance D, with the plan points placed
adaptively and equally spaced (notebook 13; ``alcpso.solvers.tolerance.refine`` is the one refinement,
``alcpso.report.tolerance`` the figures and the side-by-side table)."""

from __future__ import annotations

import time
from dataclasses import replace

from ..base.progress import reporter

COLUMNS = ("task", "D [mm]", "placement", "met", "plan points", "rounds", "total time [s]", "max deviation [mm]",
           "solve wall [s]")
INDEX = ["task", "D [mm]", "placement"]


def tolerance_study(envs, tolerances, placements=("adaptive", "uniform"), *, k_t: float = 1.0,
                    method: str | None = None, seed: int | None = None, max_plan_points: int = 200,
                    progress=None):
    """Refine every task to every tolerance with every placement, so that the plan points, total time and
    solve time a tolerance costs can be read side by side.

    Parameters
    ----------
    envs : dict
        Task name -> ``Environment`` with [robot], [path] and ``[waypoints] source = "ik"``.
    tolerances : iterable of float
        The tolerances D, mm (each set as ``[path] deviation_mm``).
    placements : iterable of str
        ``"adaptive"`` and/or ``"uniform"`` (``alcpso.solvers.tolerance.PLACEMENTS``).
    k_t : float
        Time weighting of the objective.
    method, seed : optional
        As ``alcpso.solvers.solve`` (None: the recommended solver, [seeds] default).
    max_plan_points : int
        The budget of every refinement (at least the task's own plan points).
    progress : callable(str), optional
        Told ``tolerance [i/total] ...`` after every refinement, and the refinements' own lines
        (default: the modules' loggers).

    Returns
    -------
    (pandas.DataFrame, dict)
        The table (COLUMNS, indexed by task, D and placement) and, per ``(task, D, placement)``, the
        ``alcpso.solvers.tolerance.Refinement``.

    Examples
    --------
    >>> from alcpso.task import problems
    >>> table, runs = tolerance_study({"circle": problems.task("circle_13")}, [5.0], ["adaptive"], k_t=0.5)
    >>> row = table.loc[("circle", 5.0, "adaptive")]
    >>> bool(row["met"]), bool(row["max deviation [mm]"] <= 5.0)
    (True, True)
    """
    import pandas as pd

    from ..solvers.tolerance import refine
    from ..task import environment

    say = reporter(progress, __name__)
    tolerances, placements = list(tolerances), list(placements)
    total = len(envs) * len(tolerances) * len(placements)
    rows, runs, done = [], {}, 0
    for name, base in envs.items():
        for D in tolerances:
            env = environment.with_deviation(base, D)
            env = env.with_changes(path=replace(env.path, max_plan_points=max(max_plan_points, env.path.plan_points)))
            for placement in placements:
                t0 = time.perf_counter()
                r = refine(env, k_t=k_t, method=method, seed=seed, placement=placement, progress=progress)
                wall = time.perf_counter() - t0
                runs[name, D, placement] = r
                rows.append({"task": name, "D [mm]": D, "placement": placement, "met": r.met,
                             "plan points": r.plan_points, "rounds": len(r.rounds),
                             "total time [s]": r.result.total_time, "max deviation [mm]": r.deviation.max_mm,
                             "solve wall [s]": wall})
                done += 1
                say(f"tolerance [{done}/{total}] {name}, D = {D:g} mm, {placement}: {r.plan_points} plan points, "
                    f"met {r.met}, T = {r.result.total_time:.4f} s, {wall:.1f} s")
    return pd.DataFrame(rows, columns=list(COLUMNS)).set_index(INDEX), runs
