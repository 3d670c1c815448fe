"""Other people's tools, run on our tasks: the optimisers a user would pick instead of this package's
(``optimisers``, ``ipopt``) and convergence traces of any method (``traces``), which the benchmark suite
(08_benchmark_suite) and benchmarks/peers.py compare; the time parameterisations a robot cell would run
(``controllers``: ruckig, toppra); and a physics engine to run a plan in (``simulation``: MuJoCo). Each
optional library is imported only here, inside the function that uses it.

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

from .ipopt import casadi_ipopt
from .optimisers import (
    LABELS,
    PARTICLES,
    PEERS,
    PENALTY,
    PSO_OPTIONS,
    Counted,
    available,
    cma_es,
    differential_evolution,
    pyswarms,
)
from .traces import Traced, run

__all__ = ["LABELS", "PARTICLES", "PEERS", "PENALTY", "PSO_OPTIONS", "Counted", "Traced", "available", "casadi_ipopt",
           "cma_es", "differential_evolution", "pyswarms", "run"]
