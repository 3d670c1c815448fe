"""The optimisers a user would pick instead of this package's, on a time-jerk problem, and convergence
traces of any method: what the benchmark suite (08_benchmark_suite) and benchmarks/peers.py compare.

Peers (the optional extra ``peers``: ``pip install "alcpso[peers]"``; scipy is a dependency already):

- ``pyswarms``: pyswarms' GlobalBestPSO, 40 particles (the paper's swarm), w = 0.7298,
  c1 = c2 = 1.4962 (Clerc's constriction written as inertia weight: the dynamics of our CPSO's
  chi = 0.7298, c = 2.05), |v| <= box width, out-of-box positions put on the nearest edge, its own
  uniform initial swarm. Constraints by a static exact (L1) penalty f + PENALTY sum_j max(0, g_j),
  PENALTY = 1e4, far above the largest Lagrange multiplier ALCPSO's history shows on the paper's
  task (about 30), so that a feasible optimum is also the penalised one. pyswarms draws from
  numpy's global random state only; it is seeded with ``np.random.seed(seed)`` before each run.
- ``de``: scipy's differential_evolution, vectorised, about 40 members (popsize = 40 // n, at least
  1 per dimension), constraints as one NonlinearConstraint(g, -inf, 0) (scipy's feasibility rules),
  ``rng = default_rng(seed)``, tol = 0 so that it spends its budget, no polish (it would exceed the
  budget), stopped when the next generation would not fit.
- ``cma``: CMA-ES from the ``cma`` package from the uniform start h_i = T_m / n with sigma0 = T_m / (4 n),
  the search box as its bounds, the default population, the same static L1 penalty as pyswarms,
  its own seed option (seed + 1: cma reads 0 as "from the clock"; it seeds numpy's global state),
  stopped at the budget (``maxfevals``), no output files.

A gradient-based peer, for long tasks (``benchmarks/scaling.py``), outside the budgeted suite:

- ``casadi_ipopt``: CasADi with IPOPT, as a robotics engineer would write it in an afternoon: SX
  expressions, the exact Hessian, the simultaneous formulation (h, the knot accelerations and the
  two virtual positions per joint as variables, the spline conditions as equality constraints), the
  acceleration as bounds, jerk as rows, sum(h) <= T_m as a row, velocity bounded at ``samples``
  points per interval; from the uniform start, tol 1e-8. Its answer is not repaired.

Every peer searches the solvers' box (h_i in [lo_fraction T_m / n, T_m]) and is judged by
re-evaluating its answer with ``problem.evaluate``, as every solver is.
"""

from __future__ import annotations

import atexit
import json
import math
import os
import tempfile
import time
from typing import Any

import numpy as np

from . import spline
from .errors import InputError
from .problem import TimeJerkProblem
from .schema import MIN_H, Environment
from .solvers import FEASIBILITY_TOL, METHODS

PENALTY = 1e4
PSO_OPTIONS = {"w": 0.7298, "c1": 1.4962, "c2": 1.4962}
PARTICLES = 40
PEERS = ("de", "cma", "pyswarms")
LABELS = {"recommended": "recommended (alcpso solve)", "alcpso": "ALCPSO (paper settings)",
          "penalty": "CPSO + interior penalty", "sqp": "SQP (uniform start)", "multistart": "multi-start SQP",
          "de": "scipy differential_evolution", "cma": "CMA-ES (cma)", "pyswarms": "pyswarms + static penalty",
          "casadi": "CasADi + IPOPT (velocity sampled)"}


def _box(problem, lo_fraction: float):
    from .solvers.space import box

    return box(problem, lo_fraction)


def available() -> list[str]:
    """The peers whose package is installed (scipy's DE always is)."""
    import importlib.util

    return [p for p, module in (("de", "scipy"), ("cma", "cma"), ("pyswarms", "pyswarms"))
            if importlib.util.find_spec(module) is not None]


def _need(module: str):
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
    ps = _need("pyswarms")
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
    cma = _need("cma")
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


def casadi_ipopt(problem: TimeJerkProblem, samples: int = 10, tol: float = 1e-8,
                 max_iter: int = 3000) -> tuple[np.ndarray, int, str]:
    """CasADi + IPOPT on the simultaneous formulation with velocity sampled at ``samples`` points per
    interval (ends included), torques as ours are (``_casadi_torque_rows``); re-judge its h with
    ``problem.evaluate`` (between samples it may exceed).

    Returns
    -------
    (h, iterations, note): IPOPT's h, its iteration count, its status and the build time.

    Examples
    --------
    >>> from alcpso import load, TimeJerkProblem, peers
    >>> p = TimeJerkProblem.from_environment(load(), k_t=0.5)
    >>> h, nit, note = peers.casadi_ipopt(p)
    >>> round(float(p.evaluate(h[None]).objective[0]), 2)
    81.58
    """
    ca = _need("casadi")
    t0 = time.perf_counter()
    W = problem.waypoints
    N, K = W.shape
    n = K + 1
    lim = problem.limits
    V, A, J = (np.asarray(v, float)[:, None] for v in (lim.velocity_deg_s, lim.acceleration_deg_s2,
                                                        lim.jerk_deg_s3))
    h = ca.SX.sym("h", 1, n)
    Mi = ca.SX.sym("M", N, n - 1)
    qv = ca.SX.sym("qv", N, 2)
    x = ca.vertcat(ca.vec(h), ca.vec(Mi), ca.vec(qv))
    M = ca.horzcat(ca.SX.zeros(N, 1), Mi, ca.SX.zeros(N, 1))
    q = ca.horzcat(ca.DM(W[:, :1]), qv[:, 0], ca.DM(W[:, 1:-1]), qv[:, 1], ca.DM(W[:, -1:]))
    H = ca.repmat(h, N, 1)
    M0, M1 = M[:, :-1], M[:, 1:]
    dM = M1 - M0
    v0 = (q[:, 1:] - q[:, :-1]) / H - H * (2 * M0 + M1) / 6
    v1 = (q[:, 1:] - q[:, :-1]) / H + H * (M0 + 2 * M1) / 6
    kj = problem.alpha * (1.0 - problem.k_t)
    f = problem.k_t * N * ca.sum2(h) + kj * ca.sum1(ca.sum2(dM * dM / H))
    Vc, Jc = ca.repmat(ca.DM(V), 1, n), ca.repmat(ca.DM(J), 1, n)
    rows = [(ca.horzcat(v0[:, :1], v1[:, :-1] - v0[:, 1:], v1[:, -1:]), 0.0, 0.0),
            (Jc * H - dM, 0.0, np.inf), (Jc * H + dM, 0.0, np.inf), (ca.sum2(h), -np.inf, lim.total_time_s)]
    for tau in np.linspace(0.0, 1.0, samples):
        rows.append(((v0 + H * (M0 * tau + dM * (tau * tau / 2))) / Vc, -1.0, 1.0))
    if problem.dynamics is not None:
        f = f + _casadi_torque_rows(ca, problem, q, v0, M0, dM, H, rows)
    g = ca.vertcat(*[ca.vec(r) for r, _, _ in rows])
    lbg = np.concatenate([np.full(ca.vec(r).shape[0], lo) for r, lo, _ in rows])
    ubg = np.concatenate([np.full(ca.vec(r).shape[0], hi) for r, _, hi in rows])
    amax = np.tile(A, (1, n - 1)).ravel("F")
    lbx = np.concatenate([np.full(n, MIN_H), -amax, np.full(2 * N, -np.inf)])
    ubx = np.concatenate([np.full(n, lim.total_time_s), amax, np.full(2 * N, np.inf)])
    solver = ca.nlpsol("peer", "ipopt", {"x": x, "f": f, "g": g},
                       {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": tol,
                        "ipopt.max_iter": max_iter})
    build = time.perf_counter() - t0
    h0 = problem.uniform_start()
    k = spline.solve(h0[None], W)
    x0 = np.concatenate([h0, k.M[0][:, 1:-1].ravel("F"), k.q[0][:, [1, n - 1]].ravel("F")])
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    hs = np.clip(np.array(sol["x"]).ravel()[:n], MIN_H, None)
    return hs, int(stats.get("iter_count", 0)), f"IPOPT {stats.get('return_status', '?')}, build {build:.2f} s"


def _casadi_torque_rows(ca, problem, q, v0, M0, dM, H, rows):
    """The torque rows (appended to ``rows``) and the energy term of ``casadi_ipopt``, as a CasADi user writes
    them: RNEA as an SX function (``ArmDynamics.symbolic``) at the same samples as ours (``torques.points``
    per interval, held to ``torques.MARGIN`` of the limit), mapped over the intervals; the energy by the
    same trapezoid rule. CasADi differentiates it all, exact Hessian included."""
    from .torques import MARGIN, points

    n = problem.intervals
    S = points(n)
    rnea = problem.dynamics.symbolic().map(n)
    q0 = q[:, :-1]
    taus = []
    for u in np.arange(S + 1) / S:                        # the last, u = 1, only for the energy
        pos = q0 + u * H * v0 + H * H * (u * u / 2 * M0 + u ** 3 / 6 * dM)
        vel = v0 + u * H * M0 + u * u * H * dM / 2
        acc = M0 + u * dM
        taus.append(rnea(ca.vertcat(pos, vel, acc)))       # (N, n)
    if problem.torque_limited:
        T = ca.repmat(ca.DM(MARGIN * np.asarray(problem.limits.torque_nm, float)), 1, n)
        rows.extend((tau / T, -1.0, 1.0) for tau in taus[:-1])
    if problem.k_e <= 0:
        return 0.0
    w = np.ones(S + 1)
    w[0] = w[-1] = 0.5
    h = H[0, :]
    return problem.k_e * sum(wk / S * ca.sum2(h * ca.sum1(tau * tau)) for wk, tau in zip(w, taus))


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

    from . import solvers

    for m in pkgutil.iter_modules(solvers.__path__):
        importlib.import_module(f"{solvers.__name__}.{m.name}")
    importlib.import_module("scipy.optimize")
    if method in ("cma", "pyswarms"):
        _need(method)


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
    from .study import COLUMNS, one_line

    row: dict[str, Any] = {"problem": job.problem, "method": job.method, "k_t": float(job.k_t),
                           "alpha": float(job.alpha), "seed": int(job.seed)}
    try:
        problem = TimeJerkProblem.from_environment(env, k_t=job.k_t, alpha=job.alpha)
        _warm(job.method)
        traced = Traced(problem)
        t0 = time.perf_counter()
        if job.method in METHODS:
            from .solvers import solve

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
    except Exception as exc:  # noqa: BLE001 - a failing run is a row of the benchmark, as in a study
        return {**row, **{c: None for c in COLUMNS if c not in row}, "objective": math.nan, "feasible": False,
                "h": "[]", "error": one_line(exc), "trace": "[]"}
    mv = float(e.max_violation[0])
    trace = [(min(a, nfev), b, c) for a, b, c in traced.trace] + [(nfev, wall, traced.best)]
    return {**row, "objective": float(e.objective[0]), "total_time": float(e.total_time[0]),
            "jerk_integral": float(e.jerk_integral[0]), "max_violation": mv, "feasible": mv <= FEASIBILITY_TOL,
            "nit": nit, "nfev": nfev, "wall_s": wall, "h": json.dumps([float(v) for v in h]),
            "error": "", "trace": json.dumps([[int(a), float(b), float(c)] for a, b, c in trace])}
