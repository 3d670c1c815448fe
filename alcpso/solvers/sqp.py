"""SQP (scipy SLSQP) on the time-jerk problem, and multi-start SQP for the best-known optimum.

The problem's constraints are maxima (over intervals and knots) and so only piecewise smooth; SLSQP
wants smooth ones: ``problem.smooth`` unrolls every maximum into its smooth pieces (see there).

Gradients are exact by default (``[sqp] gradient = "exact"``: ``problem.smooth(..., jacobian=True)``,
through one extra batched tridiagonal solve). ``gradient = "fd"`` keeps the earlier central
differences, all 2n perturbed points and the centre in ONE batched spline solve, with a relative step
of ``fd_step`` (good to about fd_step^2); the benchmark compares the two on the same starts.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..schema import SQPSettings
from ..task.problem import TimeJerkProblem
from .result import FEASIBILITY_TOL, History, Result
from .slsqp import minimize_many, one_blas_thread
from .space import box, scale_range, uniform_on_simplex


class _Batch:
    """f (divided by ``scale``), the constraints and their Jacobians at a batch of x, for SLSQP.

    Exact mode is ``problem.smooth(X, jacobian=True)``. The finite-difference mode evaluates every
    x's centre and 2n perturbed points in the same batch, as before exact gradients existed.
    """

    def __init__(self, problem: TimeJerkProblem, gradient: str, fd_step: float, scale: float):
        self.p = problem
        self.exact = gradient == "exact"
        self.step = fd_step
        self.scale = scale
        # A value with its exact Jacobian counts as 1 + n evaluations, what forward differences would
        # cost: nfev is compared with derivative-free methods (08's ECDFs, NSGA-II's budget in 11),
        # and the n tangent directions cost about n spline evaluations.
        n = problem.intervals
        self.cost = 1 + n if self.exact else 2 * n + 1

    def __call__(self, X: np.ndarray):
        if self.exact:
            s = self.p.smooth(X, jacobian=True)
            return s.f / self.scale, s.df / self.scale, s.c, s.dc
        k, n = X.shape
        d = self.step * np.maximum(np.abs(X), 1e-3)                      # (k, n)
        H = np.repeat(X[:, None, :], 2 * n + 1, axis=1)                  # (k, 2n + 1, n)
        idx = np.arange(n)
        H[:, 1 + idx, idx] += d
        H[:, 1 + n + idx, idx] -= d
        s = self.p.smooth(H.reshape(-1, n))
        f = s.f.reshape(k, 2 * n + 1)
        c = s.c.reshape(k, 2 * n + 1, -1)
        df = (f[:, 1:n + 1] - f[:, n + 1:]) / (2.0 * d)
        dc = ((c[:, 1:n + 1] - c[:, n + 1:]) / (2.0 * d)[..., None]).transpose(0, 2, 1)
        return f[:, 0] / self.scale, df / self.scale, c[:, 0], dc


# A screened run is repeated (from where it stopped, with more constraints) at most this often.
SCREEN_ROUNDS = 8


@dataclass
class StartResult:
    """One start's SLSQP result over its screening rounds: x, iterations, scipy's last message, major
    iterates, evaluations (nfev)."""

    x: np.ndarray
    nit: int
    message: str
    iterates: np.ndarray
    nfev: int


def run_starts(problem: TimeJerkProblem, settings: SQPSettings, X0) -> list[StartResult]:
    """SLSQP from every row of X0, all in lockstep (``slsqp.minimize_many``: one batched evaluation
    per step), each start as if it ran alone.

    Screening (``[sqp] screen`` > 0): SLSQP's cost per iteration grows with its number of
    constraints (about 4 N n; over 600 on a 6-joint, 26-interval task), and most of them are far from
    active. A run sees only those with c < screen (c = 1 - (value / limit)^2), chosen at its start
    and at its start scaled onto the limits; if its result violates one that it did not see, the
    constraints with c < screen there are added and it goes on from that point. The result is
    checked against all of them.
    """
    lo, hi = box(problem, settings.lo_fraction)
    X = np.clip(np.atleast_2d(np.asarray(X0, dtype=float)), lo, hi)
    k = X.shape[0]
    # f's scale: its value at the uniform start (a feasible, ordinary trajectory of this task), not at
    # x0: from a wild start f(x0) can be 1e10, and SLSQP's absolute ftol then stops it far too early.
    f0 = abs(float(problem.smooth(problem.uniform_start()[None, :]).f[0]))
    batch = _Batch(problem, settings.gradient, settings.fd_step, f0 if np.isfinite(f0) and f0 > 0 else 1.0)
    screen = settings.screen
    if screen > 0:
        rows = problem.smooth(X).c < screen
        # Also what is near its limit once x is scaled onto the limits (where a time-optimal run
        # heads: all of h shrinks until some limit holds it).
        s_min, _ = scale_range(problem, X)
        scaled = np.isfinite(s_min) & (s_min > 0)
        if scaled.any():
            rows[scaled] |= problem.smooth(s_min[scaled, None] * X[scaled]).c < screen
    else:
        rows = np.ones((k, problem.smooth(X[:1]).c.shape[1]), dtype=bool)
    nit = np.zeros(k, dtype=int)
    nfev = np.zeros(k, dtype=int)
    message = [""] * k
    iterates = [[x.copy()] for x in X]
    going = np.arange(k)
    for _ in range(SCREEN_ROUNDS if screen > 0 else 1):
        runs = minimize_many(batch, X[going], lo, hi, [np.flatnonzero(rows[i]) for i in going],
                             settings.maxiter, settings.ftol)
        for i, r in zip(going, runs):
            nit[i] += r.nit
            nfev[i] += r.evaluations * batch.cost
            message[i] = r.message
            iterates[i].extend(r.iterates[1:])
        finite = np.array([np.all(np.isfinite(r.x)) for r in runs])     # SLSQP can fail with NaN
        going = going[finite]
        X[going] = np.clip(np.array([r.x for r, ok in zip(runs, finite) if ok]).reshape(-1, X.shape[1]), lo, hi)
        if screen <= 0 or going.size == 0:
            break
        c = problem.smooth(X[going]).c
        unseen = (~rows[going] & (c < -0.1 * FEASIBILITY_TOL)).any(axis=1)
        going = going[unseen]
        if going.size == 0:
            break
        rows[going] |= c[unseen] < screen
    return [StartResult(X[i].copy(), int(nit[i]), message[i], np.array(iterates[i]), int(nfev[i])) for i in range(k)]


def _history(problem: TimeJerkProblem, iterates: np.ndarray) -> History:
    e = problem.evaluate(iterates)
    return History(best_objective=e.objective, best_penalised=e.objective, max_violation=e.max_violation)


def sqp(problem: TimeJerkProblem, settings: SQPSettings, x0=None) -> Result:
    """SLSQP from h_i = T_m / n (the paper's Table 4 start) unless x0 is given; deterministic."""
    t0 = time.perf_counter()
    x0 = problem.uniform_start() if x0 is None else problem.check_h(x0)[0]
    # One BLAS thread: with several, the order of summation in BLAS kernels varies and SLSQP's
    # iterates differ in the last bits from run to run (and slow down on a loaded machine).
    with one_blas_thread():
        r, = run_starts(problem, settings, x0[None, :])
    wall = time.perf_counter() - t0
    return Result.at(problem, r.x, method="sqp", nit=r.nit, nfev=r.nfev, wall_s=wall, seed=None,
                     message=f"SLSQP: {r.message}", history=_history(problem, r.iterates))


def multistart(problem: TimeJerkProblem, settings: SQPSettings, seed: int) -> Result:
    """SLSQP from the uniform start and ``starts - 1`` random ones; the best feasible wins.

    Random starts are uniform on the simplex {h >= 0, sum h <= T_m} (the region the total-time
    constraint allows), drawn from ``numpy.random.default_rng(seed)`` only.
    """
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    starts = np.vstack([problem.uniform_start(), uniform_on_simplex(rng, settings.starts - 1, problem.intervals,
                                                                    problem.limits.total_time_s)])
    with one_blas_thread():     # see sqp()
        runs = run_starts(problem, settings, starts)
    e = problem.evaluate(np.array([r.x for r in runs]))
    ok = e.max_violation <= FEASIBILITY_TOL
    key = [(not o, float(f) if o else float(v)) for o, f, v in zip(ok, e.objective, e.max_violation)]
    best = runs[min(range(len(runs)), key=key.__getitem__)]
    wall = time.perf_counter() - t0
    return Result.at(problem, best.x, method="multistart", nit=sum(r.nit for r in runs),
                     nfev=sum(r.nfev for r in runs), wall_s=wall, seed=seed,
                     message=f"multi-start SLSQP: best of {len(starts)} starts ({int(ok.sum())} feasible)",
                     history=_history(problem, best.iterates))
