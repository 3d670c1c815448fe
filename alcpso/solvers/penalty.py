"""CPSO with the interior (logarithmic) penalty, paper eqs. (12)-(13) and Table 3.

L(X, r) = f(X) - r * sum_j ln(-g_j(X)), and L = +inf where any g_j >= 0 (the barrier is undefined
there). Outer steps as in ALCPSO ("other values as in the ALCPSO method"): a fresh swarm with the
previous step's best carried in, k_max CPSO iterations on L(., r), then stop when
|L(X*, r) - f(X*)| <= eps (13), else r <- shrink * r (the paper gives no factor; see environment.toml).

A barrier needs strictly feasible particles to start from: fresh swarms come from
``space.FeasibleSampler`` (a random direction, pulled towards the uniform one until some scaling of
it is feasible, which the time scaling law of the spline gives in closed form). The carried-in best
is feasible by construction, so after the first step the global best always is.
"""

from __future__ import annotations

import time

import numpy as np

from ..schema import PenaltySettings
from ..task.problem import TimeJerkProblem
from .cpso import cpso
from .result import History, Result
from .space import FeasibleSampler, box


def barrier(f: np.ndarray, g: np.ndarray, r: float) -> np.ndarray:
    """(P,) eq. (12), +inf where a constraint is not strictly satisfied."""
    inside = np.all(g < 0.0, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        L = f - r * np.log(np.where(g < 0.0, -g, 1.0)).sum(axis=1)
    return np.where(inside, L, np.inf)


def interior_penalty(problem: TimeJerkProblem, settings: PenaltySettings, seed: int) -> Result:
    """CPSO + log barrier on the time-jerk problem; a pure function of problem, settings and seed."""
    s = settings
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    lo, hi = box(problem, s.lo_fraction)
    init = FeasibleSampler(problem, s.lo_fraction)
    r = float(s.r0)

    def F(X):
        e = problem.evaluate(X)
        return barrier(e.objective, e.g, r), np.stack([e.objective, e.max_violation], axis=1)

    x = None
    best_f, best_L, best_v, rs = [], [], [], []
    nit = nfev = 0
    converged = False
    for _ in range(s.nu_max):
        x0 = init(rng, s.particles)
        nfev += init.evaluations                   # what the sampler evaluated
        sw = cpso(F, lo, hi, particles=s.particles, iterations=s.k_max, rng=rng, c1=s.c1, c2=s.c2,
                  x0=x0, carry=None if x is None else x[None, :], velocity0=s.velocity0, edge=s.edge)
        rs.append([r])
        nit += sw.nit
        nfev += sw.nfev
        best_L.append(sw.best_value)
        best_f.append(sw.best_aux[:, 0])
        best_v.append(sw.best_aux[:, 1])
        if not np.isfinite(sw.value):               # not one strictly feasible point: give up
            break
        x = sw.x
        if abs(sw.value - sw.aux[0]) <= s.eps:       # (13)
            converged = True
            break
        r *= s.shrink
    history = History(best_objective=np.concatenate(best_f), best_penalised=np.concatenate(best_L),
                      max_violation=np.concatenate(best_v), penalties=np.array(rs))
    if x is None:
        x, how = sw.x, "no strictly feasible starting point found"
    else:
        how = (f"converged at step {len(rs)} (eq. 13, r = {r:.3g})" if converged
               else f"nu_max = {s.nu_max} steps reached without convergence")
    return Result.at(problem, x, method="penalty", nit=nit, nfev=nfev, wall_s=time.perf_counter() - t0,
                     seed=seed, message=f"interior penalty: {how}", history=history)
