"""The method this package recommends for any task: exact-gradient SQP from the uniform start and from
the best distinct points of a feasible random pool; the best feasible result wins.

Why this shape (measured over the suite, docs/solvers.md):

- SLSQP with exact gradients (``problem.smooth``) from the paper's uniform start h_i = T_m / n reaches
  the best-known optimum on every suite task and weighting, in hundredths of a second (8 intervals) to
  a few tenths (50 intervals). The swarms need seconds and stop short of it (ALCPSO with the paper's
  settings, K_T = 1: +1.4 % on 14 intervals, +6.2 % on 50).
- On the suite, every strictly feasible start that was tried reached the same optimum; random points
  of the simplex mostly do not (SLSQP stops at once: "inequality constraints incompatible"). The extra
  runs are insurance for a task whose uniform start lies in a poor basin: a pool of strictly feasible
  points (``space.FeasibleSampler``: a random direction on the simplex, scaled into its feasible
  segment), evaluated in one batch, and the ``polish`` best of them whose shapes h / sum(h) differ by
  more than ``distinct`` / n (max norm) from the uniform shape and from those taken.
- The extra runs cost the most on long tasks; their number shrinks with the task: at most ``polish``
  and at most ceil(polish_intervals / n) (n intervals), at least one.
- From ``large_intervals`` intervals on, dense SLSQP's O(n^3) work per iteration dominates; there the
  large-scale path (``largescale``: IPOPT on the sparse formulation, every limit exact) takes over when
  casadi is installed. Its answer is re-judged by ``problem.evaluate``; outside 1e-7 the SLSQP path
  runs (with it as one more start), up to ``DENSE_FALLBACK_MAX`` intervals; beyond, where dense SLSQP
  would take minutes, the answer comes back with IPOPT's reason.
- A task with dynamics (torque limits, the energy term) takes the large-scale path at any size: there
  SLSQP's smooth rows differentiate every torque sample along all n directions of h, and the pool costs a
  torque evaluation per point. On ur5_torque (14 intervals) IPOPT took 0.4 to 1.0 s for the same f
  (within 5e-9), this SLSQP path 2.4 to 2.6 s; at 7 intervals 0.3 to 0.55 s against 1.1 to 1.5 s.

Deterministic: the pool is drawn from ``numpy.random.default_rng(seed)`` only, and the SLSQP runs use one
BLAS thread.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..base.progress import reporter
from ..schema import RecommendedSettings, SQPSettings
from ..task.problem import TimeJerkProblem
from .result import FEASIBILITY_TOL, STRICT, Result, rank
from .slsqp import one_blas_thread
from .space import FeasibleSampler
from .sqp import _history, run_starts

# The most intervals dense SLSQP is tried on when the large-scale path fails: its O(n^3) iterations
# from several starts take seconds at 100 intervals and minutes at 385 (circle_385 ran past 590 s), so
# above this the large-scale answer is returned with IPOPT's reason instead.
DENSE_FALLBACK_MAX = 100


def polish_count(settings: RecommendedSettings, intervals: int) -> int:
    """SLSQP runs from the pool for a task of ``intervals`` intervals (besides the uniform start)."""
    return max(1, min(settings.polish, math.ceil(settings.polish_intervals / intervals)))


def distinct_best(H: np.ndarray, key: np.ndarray, count: int, distinct: float) -> np.ndarray:
    """Indices of up to ``count`` rows of H, best key first, whose shapes h / sum(h) differ from every
    one taken (and from the uniform shape) by more than ``distinct`` times the uniform share 1/n."""
    n = H.shape[1]
    shape = H / H.sum(axis=1, keepdims=True)
    taken = [np.full(n, 1.0 / n)]
    out = []
    for i in np.argsort(key, kind="stable"):
        if len(out) == count:
            break
        if all(np.abs(shape[i] - t).max() > distinct / n for t in taken):
            out.append(i)
            taken.append(shape[i])
    return np.array(out, dtype=int)


def hull_bound(problem: TimeJerkProblem, h: np.ndarray, within: float = 0.01) -> bool:
    """Whether a family whose NLP rows are only a sufficient hull (``Family.sparse_exact``: the joint
    ranges) is within ``within`` of its limit's scale at h, so that the exact SLSQP rows may gain."""
    if all(family.sparse_exact for family in problem.families):
        return False                     # no hull: not one more evaluation per large-scale answer
    g, at = problem.evaluate(h).g[0], 0
    for family in problem.families:
        cols = family.columns(problem)
        m = len(cols.names)
        if not family.sparse_exact and m and (g[at:at + m] > -within * np.asarray(cols.limits)).any():
            return True
        at += m
    return False


def exact_polish(problem: TimeJerkProblem, sqp_settings: SQPSettings, a, seed: int, t0: float) -> Result | None:
    """SLSQP on the exact rows from the large-scale answer ``a``; its result if strictly feasible and better.

    On the paper's arm with ranges 0.5 deg beyond its plan points (K_T = 0.5) the hull's answer was 0.47 %
    above dense SLSQP's; polished, the two agree.
    """
    with one_blas_thread():
        run = run_starts(problem, sqp_settings, a.h[None])[0]
    e = problem.evaluate(run.x)
    if not (e.max_violation[0] <= STRICT and e.objective[0] < a.objective):
        return None
    return Result.at(problem, run.x, method="recommended", nit=a.iterations + run.nit, nfev=a.iterations + run.nfev,
                     wall_s=time.perf_counter() - t0, seed=seed,
                     message=f"recommended: large-scale path, IPOPT {a.status} ({a.iterations} iterations), then "
                             f"SLSQP on the exact joint-range rows ({run.nit} iterations)")


def recommended(problem: TimeJerkProblem, settings: RecommendedSettings, sqp_settings: SQPSettings,
                seed: int, x0=None, say=None) -> Result:
    """The recommended solver; a pure function of problem, settings and seed.

    Parameters
    ----------
    problem : TimeJerkProblem
    settings : RecommendedSettings
        The environment's ``[recommended]`` section.
    sqp_settings : SQPSettings
        The environment's ``[sqp]`` section (SLSQP's maxiter, ftol, gradient, screening, bounds).
    seed : int
        Seed of the feasible pool.
    x0 : array_like (n,), optional
        A warm start (a refined plan's previous h, interpolated): one more SLSQP start, run in the
        same lockstep batch; without it the result is bit for bit what it was.
    say : callable, optional
        Gets the progress lines of a long large-scale solve and the note when casadi is missing
        (default: stderr).

    Returns
    -------
    Result
        The best strictly feasible SLSQP result (max violation <= 1e-7), else the best within the
        feasibility tolerance 1e-4, else the least violating one.

    Examples
    --------
    >>> from alcpso.task import environment
    >>> env = environment.load()
    >>> p = TimeJerkProblem.from_environment(env, k_t=1.0)
    >>> r = recommended(p, env.recommended, env.sqp, seed=1)
    >>> r.feasible, round(r.objective, 4)
    (True, 79.7703)
    """
    t0 = time.perf_counter()
    extra = []
    from . import largescale

    if problem.intervals >= settings.large_intervals or (problem.dynamics is not None and largescale.available()):
        say = reporter(say, __name__)
        if largescale.available():
            a = largescale.run(problem, tol=settings.large_tol, max_iter=settings.large_max_iter, say=say)
            if a.max_violation <= STRICT and problem.intervals <= DENSE_FALLBACK_MAX and hull_bound(problem, a.h):
                polished = exact_polish(problem, sqp_settings, a, seed, t0)
                if polished is not None:
                    return polished
            if a.max_violation <= STRICT:
                return Result.at(problem, a.h, method="recommended", nit=a.iterations, nfev=a.iterations,
                                 wall_s=time.perf_counter() - t0, seed=seed,
                                 message=f"recommended: large-scale path, IPOPT {a.status} "
                                         f"({a.iterations} iterations, set-up {a.build_s:.2f} s)")
            if problem.intervals > DENSE_FALLBACK_MAX:
                return Result.at(problem, a.h, method="recommended", nit=a.iterations, nfev=a.iterations,
                                 wall_s=time.perf_counter() - t0, seed=seed,
                                 message=f"recommended: large-scale path, IPOPT {a.status} after {a.iterations} "
                                         f"iterations at max violation {a.max_violation:.3g}; dense SLSQP is "
                                         f"not tried above {DENSE_FALLBACK_MAX} intervals (it would take "
                                         "minutes): raise [recommended] large_max_iter, or ask for --method sqp")
            extra = [a.h]
        else:
            say(f"recommended: {problem.intervals} intervals on dense SLSQP; "
                f'pip install "alcpso[dense]" (casadi) would be faster')
    rng = np.random.default_rng(seed)
    sampler = FeasibleSampler(problem, sqp_settings.lo_fraction)
    pool = sampler(rng, settings.pool)
    e = problem.evaluate(pool)
    nfev = sampler.evaluations + pool.shape[0]
    key = np.where(e.max_violation <= FEASIBILITY_TOL, e.objective, np.inf)
    picks = distinct_best(pool, key, polish_count(settings, problem.intervals), settings.distinct)
    starts = extra + [problem.uniform_start()] + [pool[i] for i in picks]
    if x0 is not None:
        starts.append(problem.check_h(x0)[0])
    with one_blas_thread():   # see sqp.sqp: bit-for-bit repeatable
        runs = run_starts(problem, sqp_settings, np.array(starts))
    ex = problem.evaluate(np.array([r.x for r in runs]))
    ok = ex.max_violation <= FEASIBILITY_TOL
    # Strictly feasible results first, then the one order of results (rank): an unconverged run may
    # end a little outside (within the 1e-4 tolerance) with a slightly lower f; it wins only if no run
    # satisfies the limits.
    keys = [(not v <= STRICT, *rank(o, f, v)) for o, f, v in zip(ok, ex.objective, ex.max_violation)]
    best = runs[min(range(len(runs)), key=keys.__getitem__)]
    nit = sum(r.nit for r in runs)
    nfev += sum(r.nfev for r in runs)
    feasible = int(ok.sum())
    wall = time.perf_counter() - t0
    return Result.at(problem, best.x, method="recommended", nit=nit, nfev=nfev, wall_s=wall, seed=seed,
                     message=f"recommended: SLSQP from the uniform start and {len(picks)} of "
                             f"{settings.pool} feasible pool points ({feasible} of {len(starts)} feasible)",
                     history=_history(problem, best.iterates))
