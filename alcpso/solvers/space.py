"""The search space of h for the swarm solvers: the box, and where fresh swarms are drawn.

Everything here follows from the problem itself (T_m, n, the limits), not from the paper's instance.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..schema import MIN_H
from ..task.problem import TimeJerkProblem


def box(problem: TimeJerkProblem, lo_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """h_i in [lo_fraction * T_m / n, T_m]: no single interval may exceed the total-time limit,
    and h stays positive (the spline needs h > 0; the problem takes h >= MIN_H)."""
    n, tm = problem.intervals, problem.limits.total_time_s
    return np.full(n, max(lo_fraction * tm / n, MIN_H)), np.full(n, tm)


def uniform_on_simplex(rng, P: int, n: int, total: float, lo=0.0) -> np.ndarray:
    """P points uniform on {h >= lo, sum(h) <= total} in n dimensions (n + 1 exponentials per point,
    normalised: the Dirichlet(1, ..., 1) with one slack coordinate). ``rng``: a numpy Generator (or
    anything with its ``exponential``, such as the RandomState that pymoo hands a sampling)."""
    E = rng.exponential(size=(P, n + 1))
    room = total - np.sum(np.broadcast_to(lo, (n,)))
    return lo + room * E[:, :n] / E.sum(axis=1, keepdims=True)


def simplex_sampler(problem: TimeJerkProblem, lo_fraction: float) -> Callable:
    """Uniform on {h >= lo, sum(h) <= T_m}: the part of the box that the total-time limit allows
    (the box itself is mostly far beyond it: a uniform point of [0, T_m]^n has sum(h) = n T_m / 2)."""
    lo, _ = box(problem, lo_fraction)
    n, total = problem.intervals, problem.limits.total_time_s

    def draw(rng: np.random.Generator, P: int) -> np.ndarray:
        return uniform_on_simplex(rng, P, n, total, lo)

    return draw


def scale_range(problem: TimeJerkProblem, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each row of H, the scales s with s*H feasible form one interval [s_min, s_max].

    Scaling every h_i by s maps the spline to Q(t / s) (same knots), so velocity, acceleration and
    jerk scale as s^-1, s^-2, s^-3 and the kinematic limits hold exactly for s >= s_min; the time
    limit holds for s <= s_max = T_m / sum(h). One batched evaluation gives both.
    """
    e = problem.evaluate(H)
    N, lim = problem.joints, problem.limits
    v = (e.g[:, :N] + lim.velocity_deg_s) / lim.velocity_deg_s
    a = (e.g[:, N:2 * N] + lim.acceleration_deg_s2) / lim.acceleration_deg_s2
    j = (e.g[:, 2 * N:3 * N] + lim.jerk_deg_s3) / lim.jerk_deg_s3
    s_min = np.maximum.reduce([v.max(axis=1), np.sqrt(a.max(axis=1)), np.cbrt(j.max(axis=1))])
    return s_min, lim.total_time_s / e.total_time


class FeasibleSampler:
    """Strictly feasible fresh swarms (an interior barrier needs them): a direction uniform on the
    simplex, then a scale uniform inside its feasible segment (see ``scale_range``).

    A random direction often has an empty segment (on a 5-joint, 13-interval arm almost every one
    does: some interval is too short for its joint's motion at any scale that fits T_m). Such a
    direction is pulled halfway towards the uniform h_i = T_m / n, up to ``rounds`` times, so the swarm
    stays as spread as the feasible set allows. Rows still empty after that (the uniform direction's
    own segment is then empty or nearly) are left infeasible, and the caller sees it.
    ``evaluations`` is what the last draw cost, for nfev.
    """

    def __init__(self, problem: TimeJerkProblem, lo_fraction: float, rounds: int = 12):
        self.problem, self.rounds = problem, rounds
        self.simplex = simplex_sampler(problem, lo_fraction)
        self.lo, self.hi = box(problem, lo_fraction)
        self.uniform = problem.uniform_start()
        self.evaluations = 0

    def __call__(self, rng: np.random.Generator, P: int) -> np.ndarray:
        D = self.simplex(rng, P)
        s_min, s_max = scale_range(self.problem, D)
        self.evaluations = P
        bad = np.flatnonzero(s_min >= s_max)
        for _ in range(self.rounds):
            if bad.size == 0:
                break
            D[bad] = 0.5 * (D[bad] + self.uniform)
            s_min[bad], s_max[bad] = scale_range(self.problem, D[bad])
            self.evaluations += bad.size
            bad = bad[s_min[bad] >= s_max[bad]]
        s = np.where(s_min < s_max, s_min + rng.random(P) * (s_max - s_min), 1.0)
        return np.clip(D * s[:, None], self.lo, self.hi)
