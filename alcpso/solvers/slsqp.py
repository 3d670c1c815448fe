"""scipy's SLSQP from many starts at once, evaluated in one batch per step (lockstep).

``scipy.optimize.minimize(method="SLSQP")`` asks for f, c and their Jacobians at one x at a time,
and on small tasks numpy's per-call overhead is most of its cost: 16 starts on the paper's
8 intervals pay it 16 times per iteration. Since scipy 1.16 SLSQP is a C routine driven from Python
by reverse communication (it returns with mode 1, "evaluate f and c at x", or -1, "evaluate their
gradients"), so one driver can step every start's SLSQP and answer all their requests with one
batched evaluation. Each start follows exactly scipy's own driving loop (``_minimize_slsqp``):
the same clipping, workspace, state and exit messages.

This is the one module that uses scipy's private ``scipy.optimize._slsqplib.slsqp``. Where it is
missing (scipy < 1.16, or a later scipy that moves it) or refuses the arguments of scipy 1.16-1.17
(with a warning), ``minimize_many`` runs the starts one after the other through the public
``minimize``, with the same answers to rounding; upgrading scipy means running ``tests/test_slsqp.py``
first.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy import __version__ as scipy_version


@functools.cache
def _routine():
    """scipy's private SLSQP routine (scipy >= 1.16), or None; imported at the first SLSQP run, so that a
    command that never runs SLSQP does not load scipy.optimize (0.13 s)."""
    try:
        from scipy.optimize._slsqplib import slsqp
    except ImportError:                           # pragma: no cover - older or newer scipy
        return None
    return slsqp

# scipy's messages for SLSQP's exit modes (``_minimize_slsqp``).
EXIT_MODES = {-1: "Gradient evaluation required (g & a)",
              0: "Optimization terminated successfully",
              1: "Function evaluation required (f & c)",
              2: "More equality constraints than independent variables",
              3: "More than 3*n iterations in LSQ subproblem",
              4: "Inequality constraints incompatible",
              5: "Singular matrix E in LSQ subproblem",
              6: "Singular matrix C in LSQ subproblem",
              7: "Rank-deficient equality constraint subproblem HFTI",
              8: "Positive directional derivative for linesearch",
              9: "Iteration limit reached"}

# evaluate(X) -> (f (k,), g (k, n), c (k, m), C (k, m, n)): values and gradients at the k rows of X.
Evaluate = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]


@dataclass
class Run:
    """One start's SLSQP run: where it ended, scipy's counts and message, its major iterates."""

    x: np.ndarray
    nit: int
    status: int
    message: str
    iterates: list = field(default_factory=list)
    evaluations: int = 0           # points at which ``evaluate`` was asked (values and gradients together)


class _Point:
    """A start's current x, the constraint rows it sees, and its last evaluation."""

    def __init__(self, x, rows):
        self.x = x
        self.rows = rows
        self.evaluations = 0
        self._cache = None         # (x, f, g, c, C) of the last point evaluated

    def cached(self) -> bool:
        return self._cache is not None and np.array_equal(self.x, self._cache[0])

    def store(self, f, g, c, C) -> None:
        self._cache = (self.x.copy(), float(f), np.array(g, dtype=float), c[self.rows], C[self.rows])
        self.evaluations += 1


class _Start(_Point):
    """The state of one SLSQP run, as ``_minimize_slsqp`` keeps it."""

    def __init__(self, x0, lo, hi, rows, maxiter, ftol):
        super().__init__(np.clip(np.asarray(x0, dtype=float).copy(), lo, hi), rows)
        n, m = self.x.size, rows.size
        self.xl = np.where(np.isfinite(lo), lo, np.nan)
        self.xu = np.where(np.isfinite(hi), hi, np.nan)
        self.state = {"acc": ftol, "alpha": 0.0, "f0": 0.0, "gs": 0.0, "h1": 0.0, "h2": 0.0, "h3": 0.0,
                      "h4": 0.0, "t": 0.0, "t0": 0.0, "tol": 10.0 * ftol, "exact": 0, "inconsistent": 0,
                      "reset": 0, "iter": 0, "itermax": int(maxiter), "line": 0, "m": m, "meq": 0,
                      "mode": 0, "n": n}
        size = n * (n + 1) // 2 + 3 * m * n + 9 * m + 8 * n * n + 35 * n + 28    # scipy's, no equalities
        if m == 0:
            size += 2 * n * (n + 1)
        self.buffer = np.zeros(size)
        self.indices = np.zeros(m + 2 * n + 2, dtype=np.int32)
        self.mult = np.zeros(m + 2 * n + 2)
        self.C = np.zeros((max(1, m), n), order="F")
        self.d = np.zeros(max(1, m))
        self.g = np.zeros(n)
        self.fx = 0.0
        self.iter_prev = 0
        self.iterates = [self.x.copy()]

    def answer(self, values: bool, gradients: bool):
        _, f, g, c, C = self._cache
        m = self.rows.size
        if values:
            self.fx = f
            self.d[:m] = c
        if gradients:
            self.g = g.copy()
            self.C[:m] = C

    def step(self) -> bool:
        """SLSQP until its next request; False when it has finished."""
        _routine()(self.state, self.fx, self.g, self.C, self.d, self.x, self.mult, self.xl, self.xu,
               self.buffer, self.indices)
        return abs(self.state["mode"]) == 1

    def after(self) -> None:
        """scipy's loop after a request is answered, or SLSQP stopped: a new major iterate is recorded."""
        if self.state["iter"] > self.iter_prev:
            self.iterates.append(self.x.copy())
        self.iter_prev = self.state["iter"]

    def run(self) -> Run:
        mode = self.state["mode"]
        return Run(self.x, int(self.state["iter"]), int(mode), EXIT_MODES.get(mode, f"exit mode {mode}"),
                   self.iterates, self.evaluations)


def one_blas_thread():
    """``threadpool_limits`` to one BLAS thread, with scipy's SLSQP (and its BLAS) loaded first: a BLAS
    library that loads inside the limit is not limited, and the first SLSQP run of a process then
    differed in its last bits from the next one. Every SLSQP run goes inside it (one BLAS thread: the
    order of summation in BLAS kernels is then fixed, and the iterates repeat bit for bit)."""
    from threadpoolctl import threadpool_limits

    _routine()
    return threadpool_limits(limits=1, user_api="blas")


def minimize_many(evaluate: Evaluate, X0: np.ndarray, lo: np.ndarray, hi: np.ndarray, rows: list,
                  maxiter: int, ftol: float) -> list[Run]:
    """Minimise f subject to c >= 0 and lo <= x <= hi by SLSQP from every row of X0, in lockstep.

    ``evaluate`` gets every point asked for in one step as one (k, n) array; ``rows[i]`` selects the
    constraints that start i sees. Each start's run is scipy's SLSQP from that start, and depends
    on the others only through the rounding of a batched evaluation.
    """
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if _routine() is None:
        return _one_by_one(evaluate, X0, lo, hi, rows, maxiter, ftol)
    starts = [_Start(x0, lo, hi, r, maxiter, ftol) for x0, r in zip(X0, rows)]
    _evaluate(evaluate, starts)                    # scipy evaluates f, g, c and C at x0 first
    for s in starts:
        s.answer(True, True)
    try:
        active = [s for s in starts if s.step()]
    except (TypeError, ValueError, KeyError) as e:  # a scipy whose private call takes other arguments
        warnings.warn(f"scipy {scipy_version}: its private SLSQP routine does not take the arguments of "
                      f"scipy 1.16-1.17 ({e}); running the starts one by one through scipy.optimize.minimize",
                      RuntimeWarning, stacklevel=2)
        return _one_by_one(evaluate, X0, lo, hi, rows, maxiter, ftol)
    while active:
        need = [s for s in active if not s.cached()]
        _evaluate(evaluate, need)
        for s in active:
            values = s.state["mode"] == 1
            s.answer(values, not values)
        for s in active:
            s.after()
        active = [s for s in active if s.step()]
    for s in starts:
        s.after()                                  # its last major iteration, if the final step made one
    return [s.run() for s in starts]


def _evaluate(evaluate: Evaluate, starts: list[_Point]) -> None:
    if not starts:
        return
    f, g, c, C = evaluate(np.stack([s.x for s in starts]))
    for i, s in enumerate(starts):
        s.store(f[i], g[i], c[i], C[i])


def _one_by_one(evaluate, X0, lo, hi, rows, maxiter, ftol) -> list[Run]:
    """The same runs through the public ``scipy.optimize.minimize``, one start after the other."""
    return [_minimize_one(evaluate, x0, lo, hi, r, maxiter, ftol) for x0, r in zip(X0, rows)]


def _minimize_one(evaluate, x0, lo, hi, rows, maxiter, ftol) -> Run:
    from scipy.optimize import minimize

    s = _Point(None, rows)

    def at(x):
        s.x = np.asarray(x, dtype=float)
        if not s.cached():
            _evaluate(evaluate, [s])
        return s._cache

    x = np.clip(np.asarray(x0, dtype=float), lo, hi)
    iterates = [x.copy()]
    res = minimize(lambda x: at(x)[1], x, jac=lambda x: at(x)[2], method="SLSQP", bounds=list(zip(lo, hi)),
                   constraints=[{"type": "ineq", "fun": lambda x: at(x)[3], "jac": lambda x: at(x)[4]}],
                   options={"maxiter": maxiter, "ftol": ftol},
                   callback=lambda xk: iterates.append(np.array(xk, dtype=float)))
    return Run(np.asarray(res.x, dtype=float), int(res.nit), int(res.status), str(res.message), iterates,
               s.evaluations)
