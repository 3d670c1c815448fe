"""How the wall time grows with the number of intervals: every task at every size, solved by the
recommended solver, by CasADi + IPOPT (when casadi is installed) and by dense SQP up to a size (notebook
14; ``alcpso.report.scaling`` draws it, ``benchmarks/scaling.py`` measures more, with repeats)."""

from __future__ import annotations

import importlib.util
import time

from ..base.progress import reporter

COLUMNS = ("task", "n", "solver", "wall [s]", "f", "max violation")
CASADI = "CasADi + IPOPT (sampled)"


def solvers_at(n: int, sqp_max: int, has_casadi: bool) -> list[str]:
    """The solvers run at ``n`` intervals: dense SQP only up to ``sqp_max`` (its time grows as n^3).

    Examples
    --------
    >>> solvers_at(200, 100, False)
    ['recommended']
    """
    return ["recommended"] + [CASADI] * has_casadi + ["sqp"] * (n <= sqp_max)


def scaling_study(tasks, sizes, *, k_t: float = 1.0, seed: int | None = None, sqp_max: int = 100,
                  progress=None):
    """Solve every task at every size with every solver and time the build and the solve, each answer
    judged by ``problem.evaluate`` (exactly, whatever the solver believed).

    Parameters
    ----------
    tasks : dict
        Task name -> callable(n) returning the ``Environment`` of n intervals.
    sizes : iterable of int
        Intervals n.
    k_t : float
        Time weighting of the objective.
    seed : int, optional
        Seed of the recommended solver's random choices (default: [seeds] default).
    sqp_max : int
        Largest n for ``method="sqp"``.
    progress : callable(str), optional
        Told ``scaling [i/total] ...`` after every solve (default: this module's logger).

    Returns
    -------
    pandas.DataFrame
        COLUMNS, one row per (task, n, solver), in the order run.

    Examples
    --------
    >>> from alcpso.task import problems
    >>> t = scaling_study({"random": lambda n: problems.random_task(3, n - 1, seed=1)}, [4], sqp_max=0)
    >>> t["solver"].iloc[0], bool(t["max violation"].iloc[0] <= 1e-6)
    ('recommended', True)
    """
    import pandas as pd

    from ..peers.ipopt import casadi_ipopt
    from ..solvers import solve
    from ..task.problem import TimeJerkProblem

    say = reporter(progress, __name__)
    sizes = list(sizes)
    has_casadi = importlib.util.find_spec("casadi") is not None
    total = len(tasks) * sum(len(solvers_at(n, sqp_max, has_casadi)) for n in sizes)
    rows = []
    for name, make in tasks.items():
        for n in sizes:
            task_env = make(n)
            p = TimeJerkProblem.from_environment(task_env, k_t=k_t)
            for solver in solvers_at(n, sqp_max, has_casadi):
                t0 = time.perf_counter()
                if solver == "recommended":
                    h = solve(p, env=task_env, seed=seed).h
                elif solver == "sqp":
                    h = solve(p, "sqp", task_env).h
                else:
                    h = casadi_ipopt(p)[0]
                wall = time.perf_counter() - t0
                e = p.evaluate(h[None])
                rows.append({"task": name, "n": n, "solver": solver, "wall [s]": wall, "f": float(e.objective[0]),
                             "max violation": float(e.max_violation[0])})
                say(f"scaling [{len(rows)}/{total}] {name} n={n} {solver}: {wall:.2f} s, f = {e.objective[0]:.8g}, "
                    f"max violation {e.max_violation[0]:.1e}")
    return pd.DataFrame(rows, columns=list(COLUMNS))
