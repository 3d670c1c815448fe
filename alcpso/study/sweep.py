"""How the path deviation falls with more plan points: the task solved at each count of plan points from
the inverse kinematics, each optimum's path deviation, total time and objective (notebook 09; the
tables and figures of it are ``alcpso.report.accuracy``)."""

from __future__ import annotations

import time

from ..base.progress import reporter
from ..schema import Environment
from ..task import accuracy as _accuracy


def plan_point_sweep(env: Environment, counts, *, k_t: float = 1.0, method: str = "sqp",
          seed: int | None = None, rate_hz: float = _accuracy.DEFAULT_RATE_HZ, progress=None):
    """Solve the task at every plan-point count and measure the tip's deviation from the path.

    Parameters
    ----------
    env : Environment
        With [robot] and [path].
    counts : iterable of int
        Plan-point counts (ends included).
    k_t : float
        Time weighting of the objective.
    method : str
        A solver of ``alcpso.solvers.METHODS``.
    seed : int, optional
        Seed of the solver's random choices (default: [seeds] default).
    rate_hz : float
        Sampling rate of the deviation.
    progress : callable(str), optional
        Told one line per count (default: this module's logger).

    Returns
    -------
    (pandas.DataFrame, dict)
        The table (one row per count) and, per count, ``{"trajectory", "deviation", "result",
        "env"}``.

    Examples
    --------
    >>> from alcpso import load, study
    >>> env = load(overrides={"sqp": {"starts": 1}})
    >>> table, runs = study.plan_point_sweep(env, [7])
    >>> bool(table.loc[7, "max deviation [mm]"] > 10)
    True
    """
    import pandas as pd

    from ..solvers import solve
    from ..task.problem import TimeJerkProblem

    say = reporter(progress, __name__)
    seed = env.seeds.default if seed is None else seed
    rows, runs = [], {}
    for count in counts:
        t0 = time.perf_counter()
        task = env.with_plan_points(count)
        problem = TimeJerkProblem.from_environment(task, k_t=k_t)
        result = solve(problem, method, task, seed=seed)
        trajectory = problem.trajectory(result.h)
        dev = _accuracy.from_environment(task, trajectory, rate_hz=rate_hz)
        runs[int(count)] = {"trajectory": trajectory, "deviation": dev, "result": result, "env": task}
        rows.append({"plan points": int(count), "total time [s]": result.total_time,
                     "jerk integral": result.jerk_integral, "objective": result.objective,
                     "feasible": bool(result.feasible), "max deviation [mm]": dev.max_mm,
                     "rms deviation [mm]": dev.rms_mm, "worst at t [s]": dev.t_max_s,
                     "worst between plan points": f"{dev.between[0]}-{dev.between[1]}",
                     "wall [s]": time.perf_counter() - t0})
        say(f"{count:3d} plan points: T = {result.total_time:.4f} s, max deviation {dev.max_mm:.4g} mm, "
            f"RMS {dev.rms_mm:.4g} mm ({time.perf_counter() - t0:.1f} s)")
    table = pd.DataFrame(rows).set_index("plan points")
    return table, runs
