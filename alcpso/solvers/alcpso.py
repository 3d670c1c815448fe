"""ALCPSO: CPSO inside an augmented-Lagrange multiplier loop (paper §3.2-3.3, as docs/formulation.md reads it).

For nu = 1, 2, ...: a fresh random swarm, one particle replaced by the previous generation's best
(step ALCPSO4), runs k_max CPSO iterations on
    L(X, lambda, r) = f + sum_j (lambda_j phi_j + r_j phi_j^2),  phi_j = max(g_j, -lambda_j / (2 r_j))  (5)-(6)
and its best X^nu is tested: for nu >= 2, stop when max(0, g(X^nu)) <= eps and
|f(X^nu) - f(X^nu-1)| <= eps (10). Otherwise lambda_j += 2 r_j phi_j (7) and r_j doubles when |g_j|
grew and exceeds eps_g, halves when |g_j| <= eps_g (8), with |g_j| read literally as the paper writes it.

At nu = 1 the paper checks (9) alone (feasibility, no convergence). ``eq9_stop = true`` does that, as
docs/formulation.md reads it; it stops whenever the first swarm's best happens to be strictly feasible, however
far from converged (for K_T = 0, whose optimum lies on sum(h) = T_m, that is most runs: median 0.7%
above the best-known, like the paper's own 1.4%). The default ``false`` reads (9) as the definition
of c used in (10), so the first stop test is at nu = 2.

If nu_max is reached without convergence, the best feasible generation best (if any) is returned.

``augmented_lagrange`` is the generic core: any vectorised ``evaluate(X) -> (f (P,), g (P, m))`` on a
box. ``alcpso`` applies it to a TimeJerkProblem and returns a Result.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..schema import ALCPSOSettings
from ..task.problem import TimeJerkProblem
from .cpso import cpso
from .result import History, Result
from .space import FeasibleSampler, box, simplex_sampler


@dataclass(frozen=True)
class Outcome:
    """What the augmented-Lagrange loop found; g in the constraints' own units."""

    x: np.ndarray
    f: float
    g: np.ndarray
    converged: bool
    nu: int                 # generations (multiplier updates + 1) run
    nit: int                # CPSO iterations in all
    nfev: int               # particle evaluations in all
    history: History


def lagrangian(f: np.ndarray, g: np.ndarray, lam: np.ndarray, r: np.ndarray) -> np.ndarray:
    """(P,) L of eq. (5) for f (P,) and g (P, m)."""
    phi = np.maximum(g, -lam / (2.0 * r))
    return f + (phi * (lam + r * phi)).sum(axis=1)


def augmented_lagrange(evaluate: Callable, lo, hi, settings: ALCPSOSettings, rng: np.random.Generator,
                       init: Callable | None = None) -> Outcome:
    """The ALCPSO loop on ``evaluate(X) -> (f, g)``, feasible where g <= 0, over the box [lo, hi].

    init(rng, P) -> (P, d) draws a fresh swarm's positions (default: uniform in the box).
    """
    s = settings

    def F(X):
        nonlocal lam, r
        f, g = evaluate(X)
        if lam is None:                              # m is known at the first evaluation
            lam = np.full(g.shape[1], float(s.lambda0))
            r = np.full(g.shape[1], float(s.r0))
        return lagrangian(f, g, lam, r), np.column_stack([f, np.maximum(g.max(axis=1), 0.0), g])

    x = fx = gx = None
    lam = r = None
    best_f, best_L, best_v, lams, rs = [], [], [], [], []
    fallback = None                                  # best feasible generation best, if not converged
    nit = nfev = 0
    converged = False
    for nu in range(1, s.nu_max + 1):
        x0 = None
        if init is not None:
            x0 = init(rng, s.particles)
            nfev += getattr(init, "evaluations", 0)    # a sampler that evaluates says so
        sw = cpso(F, lo, hi, particles=s.particles, iterations=s.k_max, rng=rng, c1=s.c1, c2=s.c2,
                  x0=x0, carry=None if x is None else x[None, :], velocity0=s.velocity0, edge=s.edge)
        lams.append(lam.copy())                      # the lambda and r this generation ran with
        rs.append(r.copy())
        nit += sw.nit
        nfev += sw.nfev
        best_L.append(sw.best_value)
        best_f.append(sw.best_aux[:, 0])
        best_v.append(sw.best_aux[:, 1])
        f_new, violation, g_new = float(sw.aux[0]), float(sw.aux[1]), sw.aux[2:]
        if violation <= s.eps and (fallback is None or f_new < fallback[1]):
            fallback = (sw.x, f_new, g_new)
        if nu == 1:
            done = s.eq9_stop and violation <= s.eps                          # (9)
        else:
            done = violation <= s.eps and abs(f_new - fx) <= s.eps            # (10)
        g_old = gx
        x, fx, gx = sw.x, f_new, g_new
        if done:
            converged = True
            break
        phi = np.maximum(gx, -lam / (2.0 * r))
        lam = lam + 2.0 * r * phi                                            # (7)
        grew = np.zeros_like(r, dtype=bool) if g_old is None else np.abs(gx) > np.abs(g_old)
        small = np.abs(gx) <= s.eps_g
        r = np.where(small, r / 2.0, np.where(grew, 2.0 * r, r))             # (8)
    if not converged and fallback is not None:
        x, fx, gx = fallback
    history = History(best_objective=np.concatenate(best_f), best_penalised=np.concatenate(best_L),
                      max_violation=np.concatenate(best_v), multipliers=np.array(lams),
                      penalties=np.array(rs))
    return Outcome(x=x, f=fx, g=gx, converged=converged, nu=nu, nit=nit, nfev=nfev, history=history)


def alcpso(problem: TimeJerkProblem, settings: ALCPSOSettings, seed: int) -> Result:
    """ALCPSO on the time-jerk problem; a pure function of problem, settings and seed (the settings'
    choices were checked when the environment loaded)."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    lo, hi = box(problem, settings.lo_fraction)

    def evaluate(H):
        e = problem.evaluate(H)
        return e.objective, e.g

    init = {"simplex": simplex_sampler, "feasible": FeasibleSampler,
            "box": lambda *_: None}[settings.init](problem, settings.lo_fraction)
    out = augmented_lagrange(evaluate, lo, hi, settings, rng, init)
    wall = time.perf_counter() - t0
    how = (f"converged at nu = {out.nu} (eq. {'9' if out.nu == 1 else '10'})" if out.converged
           else f"nu_max = {settings.nu_max} generations reached without convergence")
    return Result.at(problem, out.x, method="alcpso", nit=out.nit, nfev=out.nfev, wall_s=wall, seed=seed,
                     message=f"ALCPSO: {how}", history=out.history)
