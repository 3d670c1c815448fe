"""Convergence traces of any method, and one run of the benchmark suite (a study row with its trace)."""

from __future__ import annotations

import json
import math
import time
from typing import Any

import numpy as np

from ..base.errors import InputError
from ..schema import Environment
from ..solvers import FEASIBILITY_TOL, METHODS
from ..task.problem import TimeJerkProblem
from .optimisers import PEERS, cma_es, differential_evolution, need, pyswarms


class Traced:
    """A problem that records, for a convergence trace, the best feasible f among the rows it has
    evaluated: (rows so far, seconds since it was made, f) every time that best improves.

    Everything else is the wrapped problem's. Rows are counted as a solver asks for them, through
    ``evaluate`` or ``smooth`` (the SQP's values and exact Jacobians, one row each), so every method
    is charged alike; a batch is credited at its end (COCO counts single evaluations; a swarm's
    generation is one call here). Only ``evaluate`` can judge feasibility, so a local method's
    best improves at the points it evaluates in full (an SQP's answer, each start of a multi-start).
    """

    def __init__(self, problem: TimeJerkProblem, tol: float = FEASIBILITY_TOL):
        self._problem, self._tol = problem, tol
        self.nfev = 0
        self.best = math.inf
        self.trace: list[tuple[int, float, float]] = []
        self._t0 = time.perf_counter()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._problem, name)

    def evaluate(self, H):
        e = self._problem.evaluate(H)
        self.nfev += int(e.objective.shape[0])
        ok = e.max_violation <= self._tol
        if ok.any():
            f = float(e.objective[ok].min())
            if f < self.best:
                self.best = f
                self.trace.append((self.nfev, time.perf_counter() - self._t0, f))
        return e

    def smooth(self, H, *args, jacobian: bool = False, **kwargs):
        s = self._problem.smooth(H, *args, jacobian=jacobian, **kwargs)
        H = np.atleast_2d(H)
        self.nfev += int(H.shape[0]) * (1 + H.shape[1] if jacobian else 1)   # as the SQP counts it
        return s


def _warm(method: str) -> None:
    """Import what a run needs before its clock starts, so that no method pays a first import."""
    import importlib
    import pkgutil

    from .. import solvers

    for m in pkgutil.iter_modules(solvers.__path__):
        importlib.import_module(f"{solvers.__name__}.{m.name}")
    importlib.import_module("scipy.optimize")
    if method in ("cma", "pyswarms"):
        need(method)


def run(env: Environment, job, per_interval: int = 2000) -> dict[str, Any]:
    """One run of the benchmark suite: a study row (``alcpso.study.COLUMNS``) and its ``trace``.

    ``job`` is an ``alcpso.study.Job``; its method is one of ``alcpso.solvers.METHODS`` (run by
    ``solve`` with the environment's settings) or of PEERS (given ``per_interval`` evaluations per
    interval of h). ``nfev`` is the method's own count of rows evaluated in its search (a solver's
    ``nfev``, a peer's rows), ``wall_s`` the run's wall time, ``trace`` a JSON list of [nfev, seconds,
    best feasible f] (``Traced``) at each improvement and once more at the end, its evaluations
    capped at ``nfev``: what a solver evaluates after its search (its history, the re-evaluation of
    its answer) is bookkeeping, not search. A run that raises is a row with its error.

    Examples
    --------
    >>> from alcpso import load, peers, study
    >>> row = peers.run(load(), study.Job("paper", "sqp", 1.0, 100.0, 1))
    >>> row["feasible"], row["error"], len(json.loads(row["trace"])) >= 1
    (True, '', True)
    """
    from ..study import COLUMNS, one_line

    row: dict[str, Any] = {"problem": job.problem, "method": job.method, "k_t": float(job.k_t),
                           "alpha": float(job.alpha), "seed": int(job.seed)}
    try:
        problem = TimeJerkProblem.from_environment(env, k_t=job.k_t, alpha=job.alpha)
        _warm(job.method)
        traced = Traced(problem)
        t0 = time.perf_counter()
        if job.method in METHODS:
            from ..solvers import solve

            r = solve(traced, job.method, env, seed=job.seed)
            h, nit, nfev = r.h, int(r.nit), int(r.nfev)
        elif job.method in PEERS:
            n = problem.intervals
            runner = {"de": differential_evolution, "cma": cma_es, "pyswarms": pyswarms}[job.method]
            h, nfev, _ = runner(traced, env.alcpso.lo_fraction, job.seed, int(per_interval) * n)
            nit = 0
        else:
            raise InputError(f"unknown method {job.method!r} (choose from {', '.join(METHODS + PEERS)})")
        wall = time.perf_counter() - t0
        e = problem.evaluate(np.asarray(h, dtype=float)[None, :])
    except Exception as exc:  # any error: a failing run is a row of the benchmark, as in a study
        return {**row, **{c: None for c in COLUMNS if c not in row}, "objective": math.nan, "feasible": False,
                "h": "[]", "error": one_line(exc), "trace": "[]"}
    mv = float(e.max_violation[0])
    trace = [(min(a, nfev), b, c) for a, b, c in traced.trace] + [(nfev, wall, traced.best)]
    return {**row, "objective": float(e.objective[0]), "total_time": float(e.total_time[0]),
            "jerk_integral": float(e.jerk_integral[0]), "max_violation": mv, "feasible": mv <= FEASIBILITY_TOL,
            "nit": nit, "nfev": nfev, "wall_s": wall, "h": json.dumps([float(v) for v in h]),
            "error": "", "trace": json.dumps([[int(a), float(b), float(c)] for a, b, c in trace])}
