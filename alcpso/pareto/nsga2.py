"""The peer: pymoo's NSGA-II, as it ships, on the front's two objectives and the task's constraints.

pymoo is the optional extra ``pareto``; it is imported inside ``nsga2``, so the rest of the package
works without it.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..schema import Environment
from ..solvers.result import FEASIBILITY_TOL
from ..solvers.space import box, uniform_on_simplex
from ..task.problem import TimeJerkProblem
from .front import time_jerk
from .indicators import nondominated_mask, require_pymoo


def nsga2(env: Environment, evaluations: int, seed: int, pop_size: int = 100) -> dict[str, Any]:
    """NSGA-II (pymoo, as it ships) on (Σh, J) under the task's limits, for ``evaluations`` evaluations.

    The constraints are the problem's own g (velocity, acceleration, jerk per joint and Σh <= T_m), each
    divided by its limit so that pymoo's summed violation weighs them alike. The first population is
    uniform on the simplex Σh <= T_m, as our swarms start (uniform in the box, Σh would average
    n T_m / 2 and nothing would be feasible). Pure in its arguments (but ``wall_s``): any ``map`` runs it.

    Parameters
    ----------
    env : Environment
    evaluations : int
        The budget (pymoo's ``("n_eval", evaluations)``).
    seed : int
        pymoo's seed.
    pop_size : int

    Returns
    -------
    dict
        ``total_time``, ``jerk_integral``, ``h`` (lists, sorted by time): the final non-dominated
        points within 1e-4 of every limit, re-evaluated by our problem; ``nfev``, ``seed``, ``wall_s``.

    Examples
    --------
    >>> import alcpso
    >>> r = nsga2(alcpso.load(), 2000, seed=1, pop_size=20)
    >>> r["nfev"]
    2000
    """
    require_pymoo()
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.core.sampling import Sampling
    from pymoo.optimize import minimize

    t0 = time.perf_counter()
    env = time_jerk(env)
    p = TimeJerkProblem.from_environment(env, k_t=0.0)
    lo, hi = box(p, env.sqp.lo_fraction)
    scale = p.constraint_limits                                            # g's columns, in order
    n = p.intervals

    class TimeJerk(Problem):
        """The task as pymoo's vectorised problem: F = (Σh, J), G = g scaled by the limits."""

        def __init__(self):
            super().__init__(n_var=n, n_obj=2, n_ieq_constr=scale.size, xl=lo, xu=hi)

        def _evaluate(self, X, out, *args, **kwargs):
            e = p.evaluate(X)
            out["F"] = np.column_stack([e.total_time, e.jerk_integral])
            out["G"] = e.g / scale

    class Simplex(Sampling):
        """The first population, uniform on the simplex Σh <= T_m (as our swarms start)."""

        def _do(self, problem, n_samples, random_state=None, **kwargs):
            return uniform_on_simplex(random_state, n_samples, n, p.limits.total_time_s, lo)

    res = minimize(TimeJerk(), NSGA2(pop_size=int(pop_size), sampling=Simplex()),
                   ("n_eval", int(evaluations)), seed=int(seed), verbose=False)
    X = np.empty((0, n)) if res.X is None else np.atleast_2d(res.X)
    e = p.evaluate(X) if len(X) else None
    ok = np.zeros(0, bool) if e is None else e.max_violation <= FEASIBILITY_TOL
    T = e.total_time[ok] if e is not None else np.empty(0)
    J = e.jerk_integral[ok] if e is not None else np.empty(0)
    keep = nondominated_mask(T, J)
    order = np.argsort(T[keep], kind="stable")
    return {"total_time": T[keep][order].tolist(), "jerk_integral": J[keep][order].tolist(),
            "h": X[ok][keep][order].tolist(), "nfev": int(res.algorithm.evaluator.n_eval), "seed": int(seed),
            "wall_s": time.perf_counter() - t0}
