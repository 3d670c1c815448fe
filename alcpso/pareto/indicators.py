"""How good a front is: non-dominated filtering, and pymoo's hypervolume and IGD in one common plane.

Every front is measured in the plane of the figures, (Σh, log10 J), each scaled by the range of the
best-known front: J spans orders of magnitude along the front, and in raw units the steep end near
the minimum time would be all of the hypervolume.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..base.errors import InputError

PARETO_EXTRA = 'NSGA-II needs pymoo: pip install "alcpso[pareto]"'
DUPLICATE_RTOL = 1e-6      # points within this relative distance in both objectives are one point
# The hypervolume's reference point, in indicator space: 10 % beyond the best-known nadir.
REFERENCE = (1.1, 1.1)


def require_pymoo() -> None:
    """Raise InputError (how to install the extra) when pymoo, an optional dependency, is missing."""
    try:
        import pymoo  # noqa: F401
    except ImportError:
        raise InputError(PARETO_EXTRA) from None


def nondominated_mask(total_time, jerk, rtol: float = DUPLICATE_RTOL) -> np.ndarray:
    """True where no other point is at least as good in both objectives and better in one.

    Points that agree to ``rtol`` in both objectives count as one (the first by time, then jerk):
    two solves of the same problem differ in the last digits, and the front should not list the
    same point twice.
    """
    T, J = np.asarray(total_time, float), np.asarray(jerk, float)
    order = np.lexsort((np.arange(T.size), J, T))        # by time, then jerk, then position
    keep = np.zeros(T.size, dtype=bool)
    best = math.inf
    last_t = -math.inf
    for i in order:
        same = (math.isfinite(best) and abs(T[i] - last_t) <= rtol * abs(last_t)
                and abs(J[i] - best) <= rtol * abs(best))
        if J[i] < best and not same:
            keep[i] = True
            best, last_t = J[i], T[i]
    return keep


def nondominated(df):
    """The feasible, non-dominated rows, sorted by total time (jerk then falls strictly).

    Parameters
    ----------
    df : pandas.DataFrame
        A frame of ``front``.

    Returns
    -------
    pandas.DataFrame

    Examples
    --------
    >>> import pandas as pd
    >>> df = pd.DataFrame({"total_time": [2.0, 1.0, 3.0], "jerk_integral": [1.0, 2.0, 1.5], "feasible": True})
    >>> nondominated(df)["total_time"].tolist()
    [1.0, 2.0]
    """
    ok = df[df["feasible"].astype(bool)]
    keep = nondominated_mask(ok["total_time"], ok["jerk_integral"])
    return ok[keep].sort_values(["total_time", "jerk_integral"], kind="stable").reset_index(drop=True)


def best_known_front(*fronts: tuple[Any, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The non-dominated union of several (total_time, jerk) fronts, sorted by time."""
    T = np.concatenate([np.asarray(f[0], float) for f in fronts])
    J = np.concatenate([np.asarray(f[1], float) for f in fronts])
    keep = nondominated_mask(T, J)
    order = np.argsort(T[keep], kind="stable")
    return T[keep][order], J[keep][order]


def indicator_space(total_time, jerk, bounds: tuple[float, float, float, float]) -> np.ndarray:
    """(P, 2) objectives as the indicators see them: (Σh, log10 J), each mapped to [0, 1] by ``bounds``.

    The log is the scale of the figure: J spans orders of magnitude along the front, and in raw units
    the steep end near the minimum time would be all of the hypervolume. ``bounds`` = (T_lo, T_hi,
    logJ_lo, logJ_hi), from the best-known front (``space_bounds``), is common to every front measured.
    """
    t_lo, t_hi, j_lo, j_hi = bounds
    T, J = np.asarray(total_time, float), np.asarray(jerk, float)
    return np.column_stack([(T - t_lo) / (t_hi - t_lo), (np.log10(J) - j_lo) / (j_hi - j_lo)])


def space_bounds(total_time, jerk) -> tuple[float, float, float, float]:
    """(T_lo, T_hi, logJ_lo, logJ_hi) of a front: the scaling of ``indicator_space`` it fixes."""
    T, L = np.asarray(total_time, float), np.log10(np.asarray(jerk, float))
    return float(T.min()), float(T.max()), float(L.min()), float(L.max())


def quality(fronts: Mapping[str, tuple[Any, Any]], best_known: tuple[Any, Any],
            evaluations: Mapping[str, int] | None = None):
    """Hypervolume (pymoo HV, one reference point for all) and IGD (pymoo IGD against the best-known front).

    Parameters
    ----------
    fronts : mapping
        Name -> (total_time, jerk) arrays.
    best_known : (array, array)
        The best-known front; it also fixes the scaling of ``indicator_space``.
    evaluations : mapping, optional
        Name -> evaluations, shown in the table.

    Returns
    -------
    pandas.DataFrame
        A row per front: points, evaluations, hypervolume, ``hv % of best-known``, ``hv % of
        best-known, same size`` (of the best as many points of the best-known front:
        ``best_subset_hypervolume``), IGD.

    Examples
    --------
    >>> import numpy as np
    >>> best = (np.array([10.0, 20.0]), np.array([100.0, 1.0]))
    >>> round(float(quality({"best": best}, best).at["best", "hypervolume"]), 6)
    0.21
    """
    require_pymoo()
    import pandas as pd
    from pymoo.indicators.hv import HV
    from pymoo.indicators.igd import IGD

    bounds = space_bounds(*best_known)
    ref = np.array(REFERENCE)
    pf = indicator_space(*best_known, bounds)
    hv, igd = HV(ref_point=ref), IGD(pf)
    hv_best = float(hv(pf))
    rows = {}
    for name, (T, J) in fronts.items():
        F = indicator_space(T, J, bounds) if len(T) else np.empty((0, 2))
        v = float(hv(F)) if len(F) else 0.0
        rows[name] = {"points": len(F), "evaluations": (evaluations or {}).get(name, pd.NA), "hypervolume": v,
                      "hv % of best-known": 100.0 * v / hv_best,
                      "hv % of best-known, same size": 100.0 * v / best_subset_hypervolume(pf, len(F), ref)
                      if len(F) else 0.0,
                      "IGD": float(igd(F)) if len(F) else math.inf}
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("front")


def best_subset_hypervolume(F: np.ndarray, k: int, ref=REFERENCE) -> float:
    """The largest hypervolume of any ``k`` rows of the non-dominated set F (indicator space), exactly.

    A front of k points cannot cover what a denser one covers: the gap between neighbours costs about
    half of each step's Δx Δy, so the best-known front, made of many more points, is out of reach of a
    small front however good its points. This is the fair yardstick for a front of k points: the best
    k-point front that can be chosen from the best-known points. Dynamic programming over the points
    sorted by time (the area a point adds depends only on its right-hand neighbour in the choice):
    O(k M^2) for M points.

    Examples
    --------
    >>> F = np.array([[0.0, 1.0], [0.5, 0.2], [0.6, 0.1], [1.0, 0.0]])
    >>> round(best_subset_hypervolume(F, 1), 4), round(best_subset_hypervolume(F, 4), 4)
    (0.54, 0.65)
    """
    F = np.asarray(F, float)
    F = F[np.argsort(F[:, 0], kind="stable")]
    x, y = F[:, 0], F[:, 1]
    rx, ry = ref
    k = max(1, min(int(k), len(x)))
    later = np.arange(len(x))[None, :] > np.arange(len(x))[:, None]
    best = (rx - x) * (ry - y)                                    # one point, and it the last
    for _ in range(k - 1):
        gain = np.where(later, (x[None, :] - x[:, None]) * (ry - y)[:, None] + best[None, :], -np.inf)
        best = np.maximum(best, gain.max(axis=1))
    return float(best.max())
