"""Solvers of the time-jerk problem; each sees only ``problem.evaluate(H)`` and returns a Result.

``solve(problem, method, env, seed)`` is the one entry point that the CLI and the notebooks use.
"""

from __future__ import annotations

import numpy as np

from ..base.errors import InputError
from ..schema import Environment
from ..task.environment import check_seed, load, settings_with
from ..task.problem import TimeJerkProblem
from .result import FEASIBILITY_TOL, History, Result

# "recommended" (the default) is this package's choice for any task; "alcpso" is the paper's algorithm.
METHODS = ("recommended", "alcpso", "penalty", "sqp", "multistart")
DEFAULT_METHOD = "recommended"
SECTION = {"recommended": "recommended", "alcpso": "alcpso", "penalty": "penalty", "sqp": "sqp", "multistart": "sqp"}

__all__ = ["DEFAULT_METHOD", "METHODS", "FEASIBILITY_TOL", "History", "Result", "solve"]


def solve(problem: TimeJerkProblem, method: str | None = None, env: Environment | None = None,
          seed: int | None = None, x0=None, *, options=None) -> Result:
    """Run ``method`` with the settings of ``env``; the run is a pure function of problem, settings and seed.

    Parameters
    ----------
    problem : TimeJerkProblem
        The plan points, limits and weights (``TimeJerkProblem.from_environment(env, k_t=...)``).
    method : str, optional
        One of ``METHODS``; default ``DEFAULT_METHOD``, "recommended" (exact-gradient SQP from the
        uniform start and from a feasible random pool, docs/solvers.md); "alcpso" is the paper's
        algorithm with its ``[alcpso]`` settings.
    env : Environment, optional
        Where the solver settings come from (default: the embedded environment).
    options : settings or dict, optional
        The method's settings, as ``minimize(..., options=)`` takes them: its section's object
        (``schema.SQPSettings`` for "sqp" and "multistart", ``ALCPSOSettings``, ``PenaltySettings``,
        ``RecommendedSettings``), or a dict of that section's keys to change (checked as a file's are).
    seed : int, optional
        A whole number >= 0 that fixes every random choice (default: ``env.seeds.default``).
    x0 : array_like (n,), optional
        A warm start (an h of this problem) for "recommended" (one more SLSQP start, besides its own)
        and "sqp" (instead of the uniform start); the other methods do not take one.

    Returns
    -------
    Result
        h, objective, constraint values, feasibility, iterations, evaluations, wall time and history;
        also under scipy's names (``x``, ``fun``, ``success``, ``status``, ``message``, ``nit``, ``nfev``).

    Examples
    --------
    >>> import alcpso
    >>> env = alcpso.load()
    >>> r = alcpso.solve(alcpso.TimeJerkProblem.from_environment(env, k_t=0.5), "sqp", env)
    >>> r.success, round(r.fun, 2)
    (True, 81.58)
    >>> r = alcpso.solve(alcpso.TimeJerkProblem.from_environment(env, k_t=0.5), "sqp", options={"starts": 1})
    >>> r.success, r.nit > 0
    (True, True)
    """
    if not (hasattr(problem, "evaluate") and hasattr(problem, "intervals")):
        raise InputError(f"problem must be an alcpso.TimeJerkProblem (TimeJerkProblem.from_environment(env) "
                         f"makes one), got {type(problem).__name__} {problem!r:.60}")
    env = load() if env is None else env
    if not isinstance(env, Environment):
        raise InputError(f"env must be an alcpso.Environment (alcpso.load(path) reads one), "
                         f"got {type(env).__name__} {env!r:.60}")
    method = DEFAULT_METHOD if method is None else method
    seed = env.seeds.default if seed is None else check_seed(seed)
    if method not in METHODS:
        raise InputError(f"unknown method {method!r} (choose one of {', '.join(METHODS)})")
    if options is not None:
        section = SECTION[method]
        if isinstance(options, dict):
            options = settings_with(env, section, options, "options")
        elif type(options) is not type(getattr(env, section)):
            raise InputError(f"options: the settings of {method!r} are a {type(getattr(env, section)).__name__} "
                             f"or a dict of its keys, got {type(options).__name__}")
        env = env.with_changes(**{section: options})
    _check_memory(problem, method, env)
    if x0 is not None and method not in ("recommended", "sqp"):
        raise InputError(f"x0 (a warm start) is taken by the methods recommended and sqp, not {method!r}")
    if x0 is not None and np.shape(x0) != (problem.intervals,):
        raise InputError(f"x0 must be one h of the problem's {problem.intervals} intervals, shape "
                         f"({problem.intervals},), got shape {np.shape(x0)}")
    if method == "recommended":
        from .recommended import recommended
        return recommended(problem, env.recommended, env.sqp, seed=seed, x0=x0)
    if method == "alcpso":
        from .alcpso import alcpso
        return alcpso(problem, env.alcpso, seed=seed)
    if method == "penalty":
        from .penalty import interior_penalty
        return interior_penalty(problem, env.penalty, seed=seed)
    if method == "sqp":
        from .sqp import sqp
        return sqp(problem, env.sqp, x0=x0)
    from .sqp import multistart
    return multistart(problem, env.sqp, seed=seed)


def _check_memory(problem: TimeJerkProblem, method: str, env: Environment) -> None:
    """The chosen method's counts against the memory at hand, before it allocates (InputError naming the key).

    A swarm holds a few (particles, joints, knots) arrays per step; SLSQP holds, per start, the
    constraint Jacobian of the unrolled constraints, about 6 joints (n + 2) rows by n columns; the
    large-scale path checks its own, O(n), need.
    """
    from ..base.memory import check_count
    from ..schema.task import MAX_COUNT

    n, joints = problem.intervals, problem.joints
    row = 8 * joints * (n + 2)
    jacobian = 8 * 6 * joints * (n + 2) * n * 2
    where = env.source
    if method in ("alcpso", "penalty"):
        count = getattr(env, method).particles
        check_count(count, f"{where}: [{method}] particles", 32 * row, MAX_COUNT, "particles")
    if method in ("sqp", "multistart"):
        check_count(1 if method == "sqp" else env.sqp.starts, f"{where}: [sqp] starts", jacobian, MAX_COUNT,
                    "starts")
    if method == "recommended":
        from . import largescale
        from .recommended import DENSE_FALLBACK_MAX

        check_count(env.recommended.pool, f"{where}: [recommended] pool", 32 * row, MAX_COUNT, "points")
        large = largescale.available() and (n >= env.recommended.large_intervals or problem.dynamics is not None)
        if not large or n <= DENSE_FALLBACK_MAX:          # a long task's dense SLSQP runs on no path
            check_count(env.recommended.polish, f"{where}: [recommended] polish", jacobian, MAX_COUNT, "starts")
