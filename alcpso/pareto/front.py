"""The whole time-jerk trade-off: Pareto fronts by weighted sums and by epsilon-constraints.

A weighted sum f = K_T N Σh + α (1 − K_T) J can only reach the convex part of the front (total time,
jerk integral), and its points bunch where the front bends. The epsilon-constraint point at τ
minimises J subject to Σh <= τ (the K_T = 0 problem with the time limit τ): one point for every
cycle time, from the minimum time to T_m.

Two facts of the spline make the points cheap and robust. Scaling every h_i by c maps the trajectory
to q(t / c) (same knots), so velocity, acceleration and jerk scale as c^-1, c^-2, c^-3 and J as c^-5:
the minimum-time optimum h1 scaled to τ is a feasible start for every τ >= T_min, and the K_T = 0
optimum h0 scaled to τ is the epsilon point itself wherever it stays within the limits
(``grid.scaled_range``). Each point is then SLSQP from those anchors (and the uniform start) scaled to it:
pure top-level calls of picklable arguments, so any ``map`` (the builtin, ``alcpso.study.processes()``,
a Dask client's ``map``) runs the front.
"""

from __future__ import annotations

import builtins
import time
from collections.abc import Callable, Iterable
from dataclasses import replace
from typing import Any

import numpy as np

from ..base.errors import InputError
from ..base.progress import reporter
from ..schema import Environment
from ..solvers import METHODS, solve
from ..solvers.result import Result, rank
from ..solvers.space import simplex_sampler
from ..study import processes
from ..task.environment import check_seed
from ..task.problem import TimeJerkProblem
from .grid import check_points, epsilon_rounds, epsilon_starts, feasible_scale, refine_taus, tau_grid, weighted_starts
from .io import COLUMNS

SCHEMES = ("weighted", "epsilon")
DEFAULT_POINTS = 41
# A point's record (``point``): the columns of front.csv, then how it was solved.
RECORD = (*COLUMNS, "method", "nit", "nfev", "wall_s")
# SLSQP iterations per start of a front point: converged runs take 20-60; near the minimum time some
# wander at the iteration limit (500) within 1e-6 of their final J, at 170 evaluations an iteration.
POINT_MAXITER = 100
ANCHOR_STARTS = 8          # random simplex starts of each anchor solve, besides the deterministic ones


def time_jerk(env: Environment) -> Environment:
    """The task with ``[objective] k_e = 0``: the front trades total time against the jerk integral,
    and an energy term in its objective would put other points under the front's labels."""
    if env.objective.k_e == 0:
        return env
    return replace(env, objective=replace(env.objective, k_e=0.0))


def limited(problem: TimeJerkProblem, tau: float, k_t: float = 0.0) -> TimeJerkProblem:
    """The same task with the time limit τ and the weighting K_T (default 0: minimise the jerk).

    Parameters
    ----------
    problem : TimeJerkProblem
        The task (plan points, limits, α).
    tau : float
        The time limit Σh <= τ, s.
    k_t : float
        The weighting of the problem solved.

    Returns
    -------
    TimeJerkProblem

    Examples
    --------
    >>> import alcpso
    >>> limited(alcpso.TimeJerkProblem.from_environment(alcpso.load()), 40.0).limits.total_time_s
    40.0
    """
    # replace keeps everything else of the task, its dynamics and energy weight included
    return replace(problem, limits=replace(problem.limits, total_time_s=float(tau)), k_t=float(k_t))



def check_method(method: str, name: str = "method") -> str:
    """``method``, if a front point can be solved by it (one of METHODS); ``name``: what to report it as."""
    if method not in METHODS:
        raise InputError(f"{name} {method!r} is not a solver (choose one of {', '.join(METHODS)})")
    return method


def point(problem: TimeJerkProblem, scheme: str, starts, method: str, env: Environment,
          seed: int | None) -> dict[str, Any]:
    """One front point: ``problem`` (its K_T and time limit) solved by ``method``; a flat record.

    ``method = "sqp"`` runs SLSQP (at most POINT_MAXITER iterations) from every row of ``starts`` and
    keeps the best feasible answer (the least violation if none is; where SLSQP ends infeasible from a
    feasible start, the start itself). Any other method is ``alcpso.solvers.solve`` with the
    environment's settings and ``seed``, and ignores ``starts``. Pure and picklable (all but ``wall_s``),
    so that any ``map`` can run it.

    Parameters
    ----------
    problem : TimeJerkProblem
        The problem of the point (``limited``).
    scheme : str
        ``weighted``, ``epsilon`` or ``anchor``, copied into the record.
    starts : array_like, (S, n) or (n,)
        SLSQP's starts.
    method : str
        A solver of ``alcpso.solvers.METHODS``.
    env : Environment
        The settings of the solvers.
    seed : int or None
        The seed of a stochastic method.

    Returns
    -------
    dict
        The keys of COLUMNS, then ``method``, ``nit``, ``nfev``, ``wall_s``.

    Examples
    --------
    >>> import alcpso
    >>> env = alcpso.load()
    >>> p = limited(alcpso.TimeJerkProblem.from_environment(env), 60.0)
    >>> round(point(p, "epsilon", p.uniform_start(), "sqp", env, None)["jerk_integral"], 5)
    0.06688
    """
    from ..solvers.sqp import sqp  # scipy: not at import, as the CLI's parser reads DEFAULT_POINTS

    t0 = time.perf_counter()
    if method == "sqp":
        best, nfev, nit = None, 0, 0
        settings = replace(env.sqp, maxiter=min(env.sqp.maxiter, POINT_MAXITER))
        for x0 in np.atleast_2d(np.asarray(starts, dtype=float)):
            r = sqp(problem, settings, x0=x0)
            nfev += r.nfev
            nit += r.nit
            if not r.feasible:                   # SLSQP can leave a feasible start (h1 scaled) for worse
                at_start = Result.at(problem, x0, method="sqp", nit=0, nfev=1, wall_s=0.0, seed=None,
                                     message="the start itself")
                nfev += 1
                r = at_start if at_start.feasible else r
            if best is None or r.rank < best.rank:
                best = r
        r = best
    else:
        r = solve(problem, method, env, seed=seed)
        nfev, nit = r.nfev, r.nit
    record = {**r.record(), "scheme": scheme, "tau": float(problem.limits.total_time_s), "method": method,
              "nit": int(nit), "nfev": int(nfev), "wall_s": time.perf_counter() - t0}
    return {k: record[k] for k in RECORD}


def resolve(items) -> list:
    """A map's results in order, futures (Dask's ``client.map``) resolved."""
    return [r.result() if hasattr(r, "result") else r for r in items]


def _random_starts(problem: TimeJerkProblem, count: int, seed: int, lo_fraction: float) -> np.ndarray:
    """``count`` directions uniform on the simplex, each scaled to its least feasible time."""
    if count <= 0:
        return np.empty((0, problem.intervals))
    D = simplex_sampler(problem, lo_fraction)(np.random.default_rng(seed), count)
    return D * feasible_scale(problem, D)[:, None]


def anchors(env: Environment, map: Callable = builtins.map, seed: int | None = None,
            starts: int = ANCHOR_STARTS, progress: Callable[[str], None] | None = None
            ) -> tuple[dict[str, Any], dict[str, Any]]:
    """The two ends of the front: the minimum-time point and the K_T = 0 optimum (records of ``point``).

    Both are multi-start SLSQP: the uniform start, it scaled to fit the limits, and ``starts`` random
    simplex directions scaled to fit, drawn from ``seed``. Each start is one ``map`` call, so the starts
    share the workers. The minimum time is solved with the time limit relaxed to where the scaled
    uniform start fits, so that a task whose minimum time exceeds T_m is told apart from a solver failure.

    Parameters
    ----------
    env : Environment
    map : callable
        ``map(fn, *iterables)``; its results may be futures.
    seed : int, optional
        Default: [seeds] default.
    starts : int
        Random starts of each anchor.
    progress : callable(str), optional
        Told a line as the solves start and every few seconds while they run (default: this
        module's logger): on a long task the anchors are minutes of dense SLSQP.

    Returns
    -------
    (dict, dict)
        The minimum-time record and the K_T = 0 record.

    Raises
    ------
    InputError
        If the minimum time exceeds T_m, or nothing within the limits is found (the front is empty).

    Examples
    --------
    >>> import alcpso
    >>> h1, h0 = anchors(alcpso.load(), starts=1)
    >>> round(h1["total_time"], 3), round(h0["total_time"], 6)
    (26.59, 60.0)
    """
    seed = env.seeds.default if seed is None else int(seed)
    env = time_jerk(env)
    base = TimeJerkProblem.from_environment(env, k_t=0.0)
    t_m = base.limits.total_time_s
    uniform = base.uniform_start()
    c_u = float(feasible_scale(base, uniform)[0])
    fast = limited(base, max(t_m, 1.01 * c_u * t_m), k_t=1.0)        # the scaled uniform start fits here
    lo_fraction = env.sqp.lo_fraction
    fast_starts = np.vstack([c_u * uniform, uniform, _random_starts(base, starts, seed, lo_fraction)])
    slow_starts = np.vstack([uniform, _random_starts(base, starts, seed + 1, lo_fraction)])
    jobs = [(fast, s) for s in fast_starts] + [(base, s) for s in slow_starts]
    say = reporter(progress, __name__)
    say(f"pareto  anchors: the minimum time and the K_T = 0 optimum, {len(jobs)} SLSQP solves")
    runs = _each_noted(map(point, [p for p, _ in jobs], ["anchor"] * len(jobs), [s for _, s in jobs],
                           ["sqp"] * len(jobs), [env] * len(jobs), [seed] * len(jobs)), len(jobs), 2, say)
    h1, h0 = _best(runs[:len(fast_starts)]), _best(runs[len(fast_starts):])
    if not h1["feasible"]:
        raise InputError(f"{env.source}: no trajectory within the velocity, acceleration and jerk limits "
                         f"was found at any total time (max violation {h1['max_violation']:.3g}): "
                         "the front is empty")
    if h1["total_time"] > t_m * (1 + 1e-9):
        raise InputError(f"{env.source}: the minimum time {h1['total_time']:.6g} s exceeds [limits] "
                         f"total_time_s = {t_m:g} s: the front is empty")
    return h1, h0


def _best(records: list[dict[str, Any]]) -> dict[str, Any]:
    """The best feasible record (least objective), else the least violation; nfev and nit summed."""
    best = dict(min(records, key=lambda r: rank(r["feasible"], r["objective"], r["max_violation"])))
    best["nfev"] = sum(r["nfev"] for r in records)
    best["nit"] = sum(r["nit"] for r in records)
    return best


PROGRESS_EVERY_S = 5.0     # a progress line of the solves at most this often


def _each_noted(items, calls: int, points: int, say: Callable[[str], None] | None) -> list:
    """``resolve``, with a line every PROGRESS_EVERY_S seconds saying how many solves are done."""
    out, t0 = [], time.perf_counter()
    last = t0
    for r in items:
        out.append(r.result() if hasattr(r, "result") else r)
        now = time.perf_counter()
        if say is not None and now - last >= PROGRESS_EVERY_S and len(out) < calls:
            last = now
            left = (now - t0) / len(out) * (calls - len(out))
            say(f"pareto  {len(out)}/{calls} solves of {points} points, {now - t0:.0f} s, ~{left:.0f} s left")
    return out


def _solve(jobs, method: str, env: Environment, seed: int, map: Callable,
           say: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """The records of the points ``jobs`` ((problem, scheme, starts) each), in order.

    One map call per start (the starts of a point share the workers), the points with the most
    starts first so that the longest calls do not come last; SQP's best start wins per point.
    """
    if not jobs:
        return []
    calls = [(i, s) for i, (_, _, starts) in enumerate(jobs)
             for s in (starts if method == "sqp" else starts[:1])]
    calls.sort(key=lambda c: -len(jobs[c[0]][2]))
    runs = _each_noted(map(point, [jobs[i][0] for i, _ in calls], [jobs[i][1] for i, _ in calls],
                           [s for _, s in calls], [method] * len(calls), [env] * len(calls),
                           [seed] * len(calls)), len(calls), len(jobs), say)
    by_point: dict[int, list] = {}
    for (i, _), r in zip(calls, runs):
        by_point.setdefault(i, []).append(r)
    return [_best(by_point[i]) for i in range(len(jobs))]


def front(env: Environment, points: int = DEFAULT_POINTS, method: str = "sqp", map: Callable | None = None,
          seed: int | None = None, schemes: Iterable[str] = SCHEMES,
          progress: Callable[[str], None] | None = None, anchor_records: tuple[dict, dict] | None = None):
    """Every point of both schemes: the weightings K_T from 0 to 1, then the time limits τ from the
    minimum time to T_m, dominated points included (``nondominated`` keeps the front). A quarter of
    the τ lie on ``tau_grid``; the rest follow in rounds, where the front found so far is coarsest
    (``epsilon_rounds``, ``refine_taus``).

    Parameters
    ----------
    env : Environment
        The task and the solvers' settings.
    points : int
        Points of each scheme (>= 2).
    method : str
        The solver of each point (``point``).
    map : callable, optional
        Runs the calls: the builtin ``map``, ``alcpso.study.processes()``, a Dask client's ``map``.
        Default: one process per core. The frame is the same whichever map runs it (but ``wall_s``).
    seed : int, optional
        Default: [seeds] default.
    schemes : iterable of str
        ``weighted`` and/or ``epsilon``.
    progress : callable, optional
        Gets one line per stage (default: stderr).
    anchor_records : (dict, dict), optional
        Anchors already computed (``anchors``) for the same env and seed.

    Returns
    -------
    pandas.DataFrame
        Columns COLUMNS, then ``method``, ``nit``, ``nfev``, ``wall_s``; ``attrs["anchor_nfev"]`` (the
        anchors' evaluations) and ``attrs["t_min"]`` (the minimum time).

    Examples
    --------
    >>> import alcpso
    >>> from alcpso.pareto import nondominated
    >>> df = front(alcpso.load(), points=3, map=map, schemes=["epsilon"], progress=lambda line: None)
    >>> len(nondominated(df))
    3
    """
    import pandas as pd

    check_method(method)
    points = check_points(points)
    schemes = list(schemes)
    for s in schemes:
        if s not in SCHEMES:
            raise InputError(f"scheme {s!r} is not one of {', '.join(SCHEMES)}")
    seed = env.seeds.default if seed is None else check_seed(seed, "seed")
    say = reporter(progress, __name__)
    if map is None:
        with processes() as pmap:
            return front(env, points, method, pmap, seed, schemes, say, anchor_records)
    t0 = time.perf_counter()
    if env.objective.k_e > 0:
        say(f"pareto  {env.source}: [objective] k_e = {env.objective.k_e:g} is left out: the front trades "
            "total time against the jerk integral alone")
        env = time_jerk(env)
    a1, a0 = anchors(env, map, seed, progress=say) if anchor_records is None else anchor_records
    h1, h0 = np.array(a1["h"]), np.array(a0["h"])
    t_min = a1["total_time"]
    say(f"pareto  anchors: minimum time {t_min:.6g} s, K_T = 0 optimum J = {a0['jerk_integral']:.6g} "
        + ("(given)" if anchor_records is not None else f"({time.perf_counter() - t0:.1f} s)"))
    base = TimeJerkProblem.from_environment(env, k_t=0.0)
    t_m = base.limits.total_time_s
    k_ts = np.linspace(0.0, 1.0, points)
    jobs = []                                                    # (problem, scheme, starts)
    if "weighted" in schemes:
        for k in k_ts:
            p = limited(base, t_m, k)
            jobs.append((p, "weighted", weighted_starts(p, k, h1, h0)))
    t1 = time.perf_counter()
    records = []
    for r, count in enumerate(epsilon_rounds(points) if "epsilon" in schemes else []):
        taus = tau_grid(base, count, h1, h0) if r == 0 else refine_taus(records + [a1, a0], count, t_min, t_m)
        jobs += [(limited(base, tau, 0.0), "epsilon", epsilon_starts(base, tau, h1, h0)) for tau in taus]
        records += _solve(jobs, method, env, seed, map, say)     # round 0 with the weighted points
        jobs = []
    records += _solve(jobs, method, env, seed, map, say)
    # The weighted points by K_T, then the epsilon points by τ, whatever round found them.
    records.sort(key=lambda r: (r["scheme"] != "weighted",
                                r["k_t"] if r["scheme"] == "weighted" else r["tau"]))
    n = len(records)
    df = pd.DataFrame.from_records(records, columns=list(RECORD))
    df.attrs["anchor_nfev"] = int(a1["nfev"] + a0["nfev"])
    df.attrs["t_min"] = float(t_min)
    bad = int((~df["feasible"]).sum())
    say(f"pareto  {n} points ({', '.join(schemes)}; {method}) in {time.perf_counter() - t1:.1f} s"
        + (f"; {bad} infeasible (left off the front)" if bad else ", all feasible"))
    return df
