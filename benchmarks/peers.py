"""ALCPSO against the optimisers a user would reach for instead, on the same problem and budget.

Every peer gets ALCPSO's own number of particle evaluations for the same weighting and seed, searches
the same box (``alcpso.solvers.alcpso.box``: h_i in [lo_fraction * T_m / n, T_m]) and is judged by
re-evaluating its answer with ``problem.evaluate``: objective, max violation, feasible at the solvers'
tolerance (``FEASIBILITY_TOL``). Evaluations are counted as rows passed to ``problem.evaluate`` (for
multi-start SLSQP: its own count of spline solves, finite-difference points included).

Choices, made before looking at results and kept the same for every weighting (the pyswarms and
differential_evolution runs are ``alcpso.peers``', shared with 08_benchmark_suite):

- pyswarms GlobalBestPSO: 40 particles (the paper's swarm), w = 0.7298, c1 = c2 = 1.4962 (Clerc's
  constriction written as inertia weight: the same dynamics as our CPSO's chi = 0.7298, c = 2.05),
  |v| <= box width (as our CPSO), out-of-box positions put on the nearest edge
  (bh_strategy="nearest"), initial positions pyswarms' own (uniform in the box). Constraints by a
  static exact (L1) penalty: f + PENALTY * sum_j max(0, g_j), PENALTY = 1e4, far above the largest
  Lagrange multiplier ALCPSO's history shows on this problem (about 30), so a feasible optimum is
  also the penalised one. pyswarms draws from numpy's GLOBAL random state; we seed it with
  np.random.seed(seed) before each run, which makes the runs reproducible (pyswarms has no rng
  argument). Its logging is sent to stderr at WARNING level (pyswarms otherwise writes report.log
  into the working directory).
- scipy differential_evolution: popsize = 5 (5 x 8 dimensions = 40 members, the swarm's size),
  vectorized=True with updating="deferred" (scipy requires it), constraints as one
  NonlinearConstraint(g, -inf, 0) (scipy's feasibility rules, Lampinen 2002), rng=default_rng(seed),
  stopped by its callback when the next generation would exceed the budget, tol = 0 so that it
  spends the whole budget instead of stopping at its own convergence test, polish=False because
  polishing would call trust-constr beyond the budget. Points are memoised (``Counted``) so that
  scipy's repeated requests for the same point cost one evaluation.
- multi-start SLSQP: our ``sqp`` (analytic pieces, batched finite differences) from the starts that
  ``multistart`` uses, in the same order, for as long as the next start fits in the budget; at least
  one start even if it alone exceeds the budget (the table shows the evaluations used).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from common import log

from alcpso import peers
from alcpso.schema import Environment
from alcpso.solvers import FEASIBILITY_TOL, solve
from alcpso.task.problem import TimeJerkProblem

PENALTY, PSO_OPTIONS, PARTICLES = peers.PENALTY, peers.PSO_OPTIONS, peers.PARTICLES


@dataclasses.dataclass(frozen=True)
class Run:
    """One optimiser's answer, judged by the problem itself."""

    method: str
    k_t: float
    seed: int
    objective: float
    max_violation: float
    feasible: bool
    wall_s: float
    nfev: int
    budget: int
    note: str = ""
    error: str = ""


def _judge(problem: TimeJerkProblem, h, method: str, k_t: float, seed: int, wall: float, nfev: int,
           budget: int, note: str = "") -> Run:
    e = problem.evaluate(np.asarray(h, dtype=float)[None, :])
    mv = float(e.max_violation[0])
    return Run(method, k_t, seed, float(e.objective[0]), mv, mv <= FEASIBILITY_TOL, wall, nfev, budget, note)


def run_pyswarms(problem: TimeJerkProblem, env: Environment, seed: int, budget: int,
                 penalty: float = PENALTY) -> Run:
    """GlobalBestPSO with a static L1 penalty; budget // 40 iterations of 40 particles (alcpso.peers)."""
    t0 = time.perf_counter()
    h, nfev, note = peers.pyswarms(problem, env.alcpso.lo_fraction, seed, budget, penalty=penalty)
    wall = time.perf_counter() - t0
    return _judge(problem, h, "pyswarms GlobalBestPSO + static penalty", problem.k_t, seed, wall, nfev, budget,
                  note=note)


def run_de(problem: TimeJerkProblem, env: Environment, seed: int, budget: int) -> Run:
    """scipy differential_evolution, vectorised, NonlinearConstraint; stopped when the budget is spent."""
    t0 = time.perf_counter()
    h, nfev, note = peers.differential_evolution(problem, env.alcpso.lo_fraction, seed, budget)
    wall = time.perf_counter() - t0
    return _judge(problem, h, "scipy differential_evolution", problem.k_t, seed, wall, nfev, budget, note=note)


def run_multistart(problem: TimeJerkProblem, env: Environment, seed: int, budget: int) -> Run:
    """Multi-start SLSQP on a budget: our ``sqp`` from multistart's starts, in order, while they fit.

    The starts are drawn as ``alcpso.solvers.sqp.multistart`` draws them (the uniform start, then
    uniform on the simplex from default_rng(seed)); a start that would take the evaluations past the
    budget is discarded, with its time, and ends the run. Best feasible wins, else least violation.
    """
    from alcpso.solvers.sqp import sqp

    rng = np.random.default_rng(seed)
    n, tm = problem.intervals, problem.limits.total_time_s
    spent = kept = 0
    wall = 0.0
    best = None
    x0 = problem.uniform_start()
    while True:
        t0 = time.perf_counter()
        r = sqp(problem, env.sqp, x0=x0)
        dt = time.perf_counter() - t0
        if spent + r.nfev > budget and kept > 0:
            break
        spent += r.nfev
        wall += dt
        kept += 1
        if best is None or r.rank < best[0]:
            best = (r.rank, r.h)
        if spent >= budget:
            break
        e = rng.exponential(size=n + 1)            # row by row: the same numbers as one (S, n + 1) draw
        x0 = tm * e[:n] / e.sum()
    note = f"{kept} start{'s' if kept > 1 else ''}" + (", one start exceeds the budget" if spent > budget else "")
    return _judge(problem, best[1], "multi-start SLSQP", problem.k_t, seed, wall, spent, budget, note=note)


def multistart_reference(problem: TimeJerkProblem, env: Environment, seed: int) -> Run:
    """Multi-start SLSQP with the environment's own start count: the reference every method is measured by."""
    t0 = time.perf_counter()
    r = solve(problem, "multistart", env, seed=seed)
    wall = time.perf_counter() - t0
    log(f"best-known K_T={problem.k_t:g}: f={r.objective:.8g} ({r.message}, {wall:.1f} s)")
    return Run("best-known (multi-start SLSQP)", problem.k_t, seed, r.objective, r.max_violation, r.feasible,
               wall, r.nfev, r.nfev, note=f"{env.sqp.starts} starts")


def run_alcpso(problem: TimeJerkProblem, env: Environment, seed: int) -> Run:
    t0 = time.perf_counter()
    r = solve(problem, "alcpso", env, seed=seed)
    wall = time.perf_counter() - t0
    return Run("ALCPSO (ours)", problem.k_t, seed, r.objective, r.max_violation, r.feasible, wall, r.nfev,
               r.nfev, note=f"{len(r.history.multipliers)} generations")


PEERS = (("pyswarms", run_pyswarms), ("differential_evolution", run_de), ("multistart", run_multistart))


def compare(env: Environment, k_ts, seeds, on_error=log) -> list[Run]:
    """ALCPSO and every peer, for each weighting and seed; a peer that fails is recorded, not fatal."""
    runs = []
    for k_t in k_ts:
        problem = TimeJerkProblem.from_environment(env, k_t=k_t)
        for seed in seeds:
            a = run_alcpso(problem, env, seed)
            runs.append(a)
            log(f"peers K_T={k_t:g} seed={seed}: ALCPSO f={a.objective:.6g} viol={a.max_violation:.2g} "
                f"{a.wall_s:.2f}s, budget {a.nfev}")
            for name, fn in PEERS:
                try:
                    r = fn(problem, env, seed, a.nfev)
                except Exception as exc:  # any error: a broken peer must not sink the whole report
                    r = Run(name, k_t, seed, float("nan"), float("nan"), False, float("nan"), 0, a.nfev,
                            error=f"{type(exc).__name__}: {exc}")
                    on_error(f"  {name} failed: {r.error}")
                else:
                    log(f"  {r.method}: f={r.objective:.6g} viol={r.max_violation:.2g} {r.wall_s:.2f}s "
                        f"{r.nfev} evals ({r.note})")
                runs.append(r)
    return runs


def penalty_sensitivity(env: Environment, k_t: float, seed: int, weights=(1e2, 1e3, 1e4, 1e6)) -> list[Run]:
    """pyswarms at several static-penalty weights (is PENALTY a fair choice for the peer?)."""
    problem = TimeJerkProblem.from_environment(env, k_t=k_t)
    budget = run_alcpso(problem, env, seed).nfev
    out = [run_pyswarms(problem, env, seed, budget, penalty=w) for w in weights]
    for r in out:
        log(f"pyswarms {r.note}: f={r.objective:.6g} viol={r.max_violation:.2g}")
    return out


def blas_probe(env: Environment, k_t: float, seed: int, threads=(1, 2), starts: int = 4, repeats: int = 2):
    """Multi-start SLSQP at each OpenBLAS thread count: (threads, best wall s, h bytes) per count.

    The machine section's advice on BLAS threads rests on this: SLSQP's small dense subproblem is
    the only BLAS user among the solvers, and its speed and last bits depend on the thread count.
    """
    from common import set_blas_threads

    problem = TimeJerkProblem.from_environment(env, k_t=k_t)
    e = env.with_changes(sqp=dataclasses.replace(env.sqp, starts=starts))
    out = []
    for n in threads:
        set_blas_threads(n)
        walls, h = [], None
        for _ in range(repeats):
            t0 = time.perf_counter()
            r = solve(problem, "multistart", e, seed=seed)
            walls.append(time.perf_counter() - t0)
            h = r.h.tobytes()
        out.append((n, min(walls), h))
        log(f"BLAS probe: {n} thread(s), multi-start SLSQP ({starts} starts) {min(walls):.2f} s")
    return out
