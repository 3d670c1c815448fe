"""The population-based peers (pyswarms, scipy's differential evolution, CMA-ES) on the solvers' box, with
the evaluation counter that charges each alike."""

from __future__ import annotations

import atexit
import json
import math
import os
import tempfile

import numpy as np

from ..base.errors import InputError
from ..task.problem import TimeJerkProblem

PENALTY = 1e4
PSO_OPTIONS = {"w": 0.7298, "c1": 1.4962, "c2": 1.4962}
PARTICLES = 40
PEERS = ("de", "cma", "pyswarms")
LABELS = {"recommended": "recommended (alcpso solve)", "alcpso": "ALCPSO (paper settings)",
          "penalty": "CPSO + interior penalty", "sqp": "SQP (uniform start)", "multistart": "multi-start SQP",
          "de": "scipy differential_evolution", "cma": "CMA-ES (cma)", "pyswarms": "pyswarms + static penalty",
          "casadi": "CasADi + IPOPT (velocity sampled)"}


def _box(problem, lo_fraction: float):
    from ..solvers.space import box

    return box(problem, lo_fraction)


def available() -> list[str]:
    """The peers whose package is installed (scipy's DE always is)."""
    import importlib.util

    return [p for p, module in (("de", "scipy"), ("cma", "cma"), ("pyswarms", "pyswarms"))
            if importlib.util.find_spec(module) is not None]


def need(module: str):
    """The optional peer ``module``, imported; InputError naming the extra that installs it."""
    import importlib

    if module == "pyswarms":
        _quiet_pyswarms()                          # before the import: pyswarms sets up its logging there
    try:
        return importlib.import_module(module)
    except ImportError:
        raise InputError(f"the peer {module!r} is an optional extra: pip install \"alcpso[peers]\"") from None


class Counted:
    """problem.evaluate that counts distinct points and memoises them.

    scipy's DE asks for the constraints of a whole trial population, then for the objective of its
    feasible members, and - while no member is feasible - re-checks the whole population every
    generation, and checks its best point once more for every intermediate result. With the memo a
    point costs one evaluation however often it is asked for, so DE is charged what it needs.
    """

    def __init__(self, problem: TimeJerkProblem):
        self.problem = problem
        self.nfev = 0
        self._memo: dict[bytes, tuple[float, np.ndarray]] = {}

    def __call__(self, H: np.ndarray):
        """(P,) objective and (P, m) constraints; every row is counted (the PSO peers never repeat one)."""
        e = self.problem.evaluate(H)
        self.nfev += H.shape[0]
        return e.objective, e.g

    def penalised(self, H: np.ndarray, penalty: float = PENALTY) -> np.ndarray:
        """The static exact (L1) penalty f + penalty * sum_j max(0, g_j) of every row."""
        f, g = self(H)
        return f + penalty * np.maximum(g, 0.0).sum(axis=1)

    def _rows(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Objective and constraints for DE's (d, S) or (d,) input, evaluating only unseen points."""
        H = np.ascontiguousarray(np.atleast_2d(np.asarray(X, dtype=float).T))
        keys = [h.tobytes() for h in H]
        if not keys:                               # DE asks for the objective of no feasible member
            return np.empty(0), np.empty((0, 0))
        new = [i for i, k in enumerate(keys) if k not in self._memo]
        if new:
            f, g = self(H[new])
            for j, i in enumerate(new):
                self._memo[keys[i]] = (float(f[j]), g[j])
        f = np.array([self._memo[k][0] for k in keys])
        g = np.array([self._memo[k][1] for k in keys])
        return f, g

    def constraints(self, X: np.ndarray) -> np.ndarray:
        """DE's vectorised constraint call: X is (d, S) (or (d,)), returns (m, S) (or (m,))."""
        g = self._rows(X)[1]
        return g.T if np.ndim(X) == 2 else g[0]

    def objective(self, X: np.ndarray) -> np.ndarray:
        """DE's vectorised objective call: (d, S) -> (S,), or (d,) -> scalar."""
        f = self._rows(X)[0]
        return f if np.ndim(X) == 2 else f[0]


def _quiet_pyswarms() -> None:
    """Point pyswarms' Reporter at a logging config (its documented LOG_CFG hook): stderr, WARNING only
    (pyswarms otherwise writes report.log into the working directory)."""
    if os.environ.get("LOG_CFG"):
        return
    config = {"version": 1, "disable_existing_loggers": False,
              "handlers": {"stderr": {"class": "logging.StreamHandler", "level": "WARNING"}},
              "loggers": {"pyswarms": {"handlers": ["stderr"], "level": "WARNING", "propagate": False}}}
    fd, path = tempfile.mkstemp(prefix="pyswarms-log-", suffix=".yaml")
    with os.fdopen(fd, "w") as f:
        json.dump(config, f)                       # JSON is valid YAML
    os.environ["LOG_CFG"] = path
    atexit.register(lambda: os.path.exists(path) and os.unlink(path))


def pyswarms(problem: TimeJerkProblem, lo_fraction: float, seed: int, budget: int,
             penalty: float = PENALTY) -> tuple[np.ndarray, int, str]:
    """GlobalBestPSO with a static L1 penalty, budget // 40 iterations of 40 particles.

    Returns
    -------
    (h, nfev, note): the swarm's best point, the rows it evaluated, a short note.

    Examples
    --------
    >>> from alcpso import load, TimeJerkProblem, peers
    >>> h, nfev, note = peers.pyswarms(TimeJerkProblem.from_environment(load()), 1e-3, 1, 400)
    >>> nfev, h.shape
    (400, (8,))
    """
    ps = need("pyswarms")
    lo, hi = _box(problem, lo_fraction)
    span = float((hi - lo).max())
    count = Counted(problem)
    np.random.seed(seed)                           # pyswarms uses numpy's global random state only
    opt = ps.single.GlobalBestPSO(n_particles=PARTICLES, dimensions=problem.intervals,
                                  options=dict(PSO_OPTIONS), bounds=(lo, hi), bh_strategy="nearest",
                                  velocity_clamp=(-span, span))
    _, pos = opt.optimize(lambda X: count.penalised(X, penalty), iters=max(1, budget // PARTICLES), verbose=False)
    return np.asarray(pos, dtype=float), count.nfev, f"penalty {penalty:g}"


def differential_evolution(problem: TimeJerkProblem, lo_fraction: float, seed: int,
                           budget: int) -> tuple[np.ndarray, int, str]:
    """scipy's differential_evolution, vectorised, NonlinearConstraint; stopped when the budget is spent.

    Returns
    -------
    (h, nfev, note)

    Examples
    --------
    >>> from alcpso import load, TimeJerkProblem, peers
    >>> h, nfev, note = peers.differential_evolution(TimeJerkProblem.from_environment(load()), 1e-3, 1, 400)
    >>> nfev <= 400 + 40
    True
    """
    from scipy.optimize import NonlinearConstraint
    from scipy.optimize import differential_evolution as de

    lo, hi = _box(problem, lo_fraction)
    count = Counted(problem)
    popsize = max(1, PARTICLES // problem.intervals)
    members = popsize * problem.intervals

    def out_of_budget(intermediate_result) -> bool:
        return count.nfev + members > budget       # the next generation would not fit

    res = de(count.objective, list(zip(lo, hi)), popsize=popsize, callback=out_of_budget,
             maxiter=max(1, 2 * budget // members), tol=0.0, atol=0.0, polish=False, vectorized=True,
             updating="deferred", rng=np.random.default_rng(seed),
             constraints=NonlinearConstraint(count.constraints, -np.inf, 0.0))
    return np.asarray(res.x, dtype=float), count.nfev, f"{members} members, {res.nit} generations"


def cma_es(problem: TimeJerkProblem, lo_fraction: float, seed: int, budget: int,
           penalty: float = PENALTY) -> tuple[np.ndarray, int, str]:
    """CMA-ES (``cma``) from the uniform start on the static L1 penalty, one batched evaluation per
    generation; stopped at the budget.

    Returns
    -------
    (h, nfev, note): the best point it evaluated, the rows it evaluated, a short note.

    Examples
    --------
    >>> from alcpso import load, TimeJerkProblem, peers
    >>> h, nfev, note = peers.cma_es(TimeJerkProblem.from_environment(load()), 1e-3, 1, 400)
    >>> nfev <= 400
    True
    """
    cma = need("cma")
    lo, hi = _box(problem, lo_fraction)
    n = problem.intervals
    count = Counted(problem)
    es = cma.CMAEvolutionStrategy(problem.uniform_start(), problem.limits.total_time_s / (4.0 * n),
                                  # cma seeds numpy's global state from "seed"; 0 would mean "from the clock"
                                  {"bounds": [lo.tolist(), hi.tolist()], "seed": int(seed) + 1,
                                   "verbose": -9, "verb_log": 0, "verb_disp": 0, "maxfevals": budget})
    best_x, best_f = problem.uniform_start(), math.inf
    while not es.stop() and count.nfev + es.popsize <= budget:
        X = np.asarray(es.ask(), dtype=float)
        f = count.penalised(X, penalty)
        es.tell(list(X), f.tolist())
        i = int(np.argmin(f))
        if f[i] < best_f:
            best_x, best_f = X[i].copy(), float(f[i])
    return best_x, count.nfev, f"population {es.popsize}, {es.countiter} generations"
