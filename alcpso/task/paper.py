"""The paper's Tables 1-4 as printed, for comparing our numbers against (data/paper/README.md), and
the rule that says when a task is the paper's, so that the notebooks show the paper's columns
exactly where they mean something (docs/formulation.md, "When a task is the paper's")."""

from __future__ import annotations

import numpy as np

from ..base import resources
from ..base.errors import InputError
from ..schema import Environment
from .waypoints import plan_points as task_points

DATA = resources.data("paper")
TABLES = (1, 2, 3, 4)
# Table n of the paper reports this method (Table 1 is the plan points).
TABLE_OF_METHOD = {"alcpso": 2, "penalty": 3, "sqp": 4}
K_T = (1.0, 0.8, 0.5, 0.2, 0.0)       # the weightings of Tables 2 and 4
PLAN_POINT_TOLERANCE_DEG = 0.3         # our IK reproduces Table 1 to 0.25 deg


def table(n: int):
    """Table ``n`` of the paper as a pandas DataFrame, with the paper's empty cells ("/") as NaN.

    Table 1: index ``joint`` (1..3), integer columns = plan-point numbers 1, 3, 4, 5, 6, 7, 9 (the
    virtual knots 2 and 8 have no value), degrees. Tables 2-4: index ``parameter`` (h1..h8, sum_h,
    jerk_integral, objective, time_s), columns ``initial`` and ``kt_<K_T>``.
    """
    import pandas as pd  # here, so that `import alcpso` stays light

    if n not in TABLES:
        raise InputError(f"the paper has tables {', '.join(map(str, TABLES))}; got {n!r}")
    df = pd.read_csv(DATA / f"table{n}.csv", index_col=0)
    if n == 1:
        df.columns = df.columns.astype(int)
    return df.astype(float)


def plan_points() -> np.ndarray:
    """Table 1 as a (joints, plan points) array in degrees."""
    return table(1).to_numpy(dtype=float)


def h(n: int, label: str) -> np.ndarray:
    """The printed h (four decimals) of Table ``n`` for one weighting column (``kt_1``, ``initial``)."""
    t = table(n)
    rows = [r for r in t.index if r[0] == "h" and r[1:].isdigit()]
    return t.loc[rows, label].to_numpy(dtype=float)


def is_papers_task(env: Environment, waypoints: np.ndarray | None = None) -> bool:
    """True when ``env`` poses the paper's problem: 3 joints, plan points within 0.3 deg of Table 1,
    limits 3 deg/s, 3 deg/s², 5 deg/s³ on every joint, T_m = 60 s and alpha = 100 (any weightings).

    ``waypoints`` (joints, points) saves recomputing the plan points when the caller has them.

    Examples
    --------
    >>> import alcpso
    >>> from alcpso.task import paper
    >>> paper.is_papers_task(alcpso.load())
    True
    """
    lim, ref = env.limits, plan_points()
    if env.joints != ref.shape[0] or env.objective.alpha != 100.0 or lim.total_time_s != 60.0:
        return False
    if any(v != 3.0 for v in lim.velocity_deg_s + lim.acceleration_deg_s2) or any(v != 5.0 for v in lim.jerk_deg_s3):
        return False
    if waypoints is None and env.waypoints.source == "ik" and env.path is not None and \
            env.path.plan_points != ref.shape[1]:
        return False                                   # another plan-point count: no IK needed to say so
    w = np.asarray(task_points(env) if waypoints is None else waypoints, dtype=float)
    return w.shape == ref.shape and bool(np.abs(w - ref).max() <= PLAN_POINT_TOLERANCE_DEG)
