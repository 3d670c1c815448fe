"""Where the points of a front go, and where their solves start: all from the front's two ends.

Scaling every h_i by c maps the trajectory to q(t / c) (same knots), so velocity, acceleration and
jerk scale as c^-1, c^-2, c^-3 and J as c^-5. So the minimum-time optimum h1 scaled to τ is a
feasible start for every τ >= T_min, and the K_T = 0 optimum h0 scaled to τ is the epsilon point
itself wherever it stays within the limits (``scaled_range``); the same bound places the time limits
(``tau_grid``) before any point is solved. Later rounds go where the front found so far is coarsest.
"""

from __future__ import annotations

import heapq
import math
from typing import Any

import numpy as np

from ..base.errors import InputError
from ..base.memory import check_count
from ..solvers.space import scale_range
from ..task.problem import TimeJerkProblem
from .indicators import best_known_front, indicator_space, space_bounds

# Fronts of fewer epsilon points are solved in one round on ``tau_grid``.
REFINE_FROM = 8


# More points per scheme are refused before any solve (each is an optimisation of its own, with its starts
# and records held until the front is built: about POINT_BYTES apiece).
MAX_POINTS = 100_000
POINT_BYTES = 65536


def check_points(points: int, name: str = "points") -> int:
    """``points`` as an int, if it is a whole number in [2, MAX_POINTS] that fits in memory; ``name`` is
    what a bad value is reported as."""
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points <= 1:
        raise InputError(f"{name} must be a whole number >= 2 (the front spans the minimum time to T_m), "
                         f"got {points!r}")
    return check_count(int(points), name, POINT_BYTES, MAX_POINTS, "points per scheme")


def feasible_scale(problem: TimeJerkProblem, H) -> np.ndarray:
    """(P,) the least c with c·h within every velocity, acceleration and jerk limit (time limit aside).

    Velocity, acceleration and jerk scale as c^-1, c^-2, c^-3 (``alcpso.solvers.space.scale_range``).
    """
    return scale_range(problem, np.atleast_2d(np.asarray(H, dtype=float)))[0]


def scaled_range(problem: TimeJerkProblem, h0: np.ndarray) -> float:
    """The least τ down to which h0 scaled to τ stays within the kinematic limits (s_min(h0) Σh0).

    For τ from there to Σh0 the scaled K_T = 0 optimum is the epsilon point itself: any h feasible at τ,
    scaled up to Σh0, is feasible for the K_T = 0 problem, so J(h) (τ / Σh0)^-5 >= J(h0), i.e.
    J(h) >= J(h0 τ / Σh0). The front there is J(h0) (Σh0 / τ)^5, exactly (given that h0 is optimal).
    """
    return float(feasible_scale(problem, h0)[0] * h0.sum())


def epsilon_starts(problem: TimeJerkProblem, tau: float, h1: np.ndarray, h0: np.ndarray) -> np.ndarray:
    """Starts of the epsilon point at τ: h0 scaled to τ (alone where it is the optimum, ``scaled_range``),
    else also the uniform start τ / n and h1 scaled to τ (feasible for every τ >= Σh1)."""
    n = problem.intervals
    first = h0 * (tau / h0.sum())
    if tau >= scaled_range(problem, h0):
        return first[None, :]
    return np.vstack([first, np.full(n, tau / n), h1 * (tau / h1.sum())])


def weighted_starts(problem: TimeJerkProblem, k_t: float, h1: np.ndarray, h0: np.ndarray) -> np.ndarray:
    """Starts of the weighted point at K_T: h0 scaled by c*, alone where that is the optimum, else also
    the mean of the anchors and h1.

    Every h with Σh = τ <= Σh0 has J(h) >= J(h0) (Σh0 / τ)^5 (``scaled_range``), so
    g(τ) = K_T N τ + α (1 − K_T) J(h0) (Σh0 / τ)^5 bounds f from below, with equality on the scaled
    range. g is convex with its least value at c* Σh0, c* = (5 α (1 − K_T) J(h0) / (K_T N Σh0))^(1/6);
    where c* Σh0 falls in the scaled range (or beyond Σh0: then c* = 1) the optimum is c* h0.
    """
    t0, j0 = h0.sum(), float(problem.evaluate(h0[None, :]).jerk_integral[0])
    lo = scaled_range(problem, h0) / t0
    if k_t <= 0.0:
        c = 1.0
    else:
        c = min(1.0, (5.0 * problem.alpha * (1.0 - k_t) * j0 / (k_t * problem.joints * t0)) ** (1.0 / 6.0))
    if c >= lo:
        return (c * h0)[None, :]
    return np.vstack([lo * h0, 0.5 * (h0 + h1), h1])


def tau_grid(problem: TimeJerkProblem, points: int, h1: np.ndarray, h0: np.ndarray) -> np.ndarray:
    """``points`` time limits from Σh1 (the minimum time) to T_m, evenly spread along the front.

    Evenly in τ, the few points near the minimum time would each drop J by a large factor (the front
    is steep there) and the far end would be crowded. So τ is spread evenly in arc length of a proxy
    of the front in the indicators' plane (τ and log10 J, each scaled by its range), known from the
    anchors alone: exact on the scaled range (``scaled_range``: J(h0) (Σh0 / τ)^5), a straight line in
    log J from the minimum-time point to where that range begins.
    """
    points = check_points(points)
    t1, t_m = float(h1.sum()), problem.limits.total_time_s
    if points == 2 or t_m <= t1:
        return np.linspace(t1, t_m, points)
    e = problem.evaluate(np.vstack([h1, h0]))
    j1, j0, t0 = np.log10(e.jerk_integral[0]), np.log10(e.jerk_integral[1]), float(h0.sum())
    tc = min(max(scaled_range(problem, h0), t1), t_m)
    jc = j0 + 5.0 * np.log10(t0 / tc)
    t = np.linspace(t1, t_m, 2001)
    logj = np.where(t >= tc, j0 + 5.0 * np.log10(t0 / np.maximum(t, 1e-300)),
                    j1 + (jc - j1) * (t - t1) / max(tc - t1, 1e-300))
    x, y = (t - t1) / (t_m - t1), (logj - logj.min()) / max(np.ptp(logj), 1e-300)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    taus = np.interp(np.linspace(0.0, arc[-1], points), arc, t)
    taus[0], taus[-1] = t1, t_m
    return taus


def epsilon_rounds(points: int) -> list[int]:
    """How many time limits each round of the epsilon scheme solves: a quarter of them (at least 2)
    on ``tau_grid``, then half of the rest, half again, ..., each round placed where the front found
    so far is coarsest (``refine_taus``). A first round of a half instead of a quarter covered the same
    to 0.05 % of the hypervolume on the paper's task and five_joint; fewer points on the proxy leave
    more to where the front really is coarse."""
    out, left = [], int(points)
    first = max(2, math.ceil(left / 4)) if left >= REFINE_FROM else left
    out.append(first)
    left -= first
    while left > 0:
        take = left if left <= 2 else math.ceil(left / 2)
        out.append(take)
        left -= take
    return out


def refine_taus(records: list[dict[str, Any]], count: int, t_min: float, t_m: float) -> np.ndarray:
    """``count`` new time limits where the front found so far leaves the most hypervolume uncovered.

    Between two neighbours of the front, a (Δx, Δy) step in the indicators' plane (``indicator_space``)
    leaves about Δx Δy / 2 uncovered; k points spread evenly inside it leave 1 / (k + 1) of that. The
    limits go, one at a time, to the step whose next point covers the most (a greedy choice), and
    are spread evenly in time inside each step.
    """
    ok = [r for r in records if r["feasible"]]
    T, J = best_known_front(([r["total_time"] for r in ok], [r["jerk_integral"] for r in ok]))
    if T.size < 2:
        return np.linspace(t_min, t_m, count + 2)[1:-1]
    F = indicator_space(T, J, space_bounds(T, J))
    area = np.diff(F[:, 0]) * -np.diff(F[:, 1])
    inside = np.zeros(area.size, dtype=int)
    heap = [(-a / 2.0, i) for i, a in enumerate(area)]           # gain of a first point: A - A / 2
    heapq.heapify(heap)
    for _ in range(count):
        _, i = heapq.heappop(heap)
        inside[i] += 1
        k = inside[i]
        heapq.heappush(heap, (-(area[i] / (k + 1) - area[i] / (k + 2)), i))
    taus = [T[i] + (T[i + 1] - T[i]) * np.arange(1, k + 1) / (k + 1) for i, k in enumerate(inside) if k]
    return np.concatenate(taus) if taus else np.empty(0)

