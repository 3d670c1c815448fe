"""One result type for every solver, in the spirit of scipy's OptimizeResult."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..task.problem import TimeJerkProblem

FEASIBILITY_TOL = 1e-4  # max violation, in the constraint's own units, that still counts as feasible
STRICT = 1e-7           # ... that counts as exactly feasible: where a method may stop, and a benchmark compares f


@dataclass(frozen=True)
class History:
    """Convergence history, so that a notebook can plot how a run got where it ended.

    Attributes
    ----------
    best_objective : ndarray, shape (iterations,)
        Objective f of the best point after each CPSO or SQP iteration.
    best_penalised : ndarray, shape (iterations,)
        The merit the method minimised at that point (augmented Lagrangian, barrier, or f itself).
    max_violation : ndarray, shape (iterations,)
        Largest constraint value g of that point, in the constraint's own unit (<= 0 is feasible).
    multipliers : ndarray, shape (outer, m)
        Lagrange multipliers lambda after each outer (multiplier) update; empty for SQP.
    penalties : ndarray, shape (outer, m)
        Penalty factors r after each outer update; empty for SQP.
    """

    best_objective: np.ndarray = field(default_factory=lambda: np.empty(0))   # (iterations,)
    best_penalised: np.ndarray = field(default_factory=lambda: np.empty(0))   # (iterations,)
    max_violation: np.ndarray = field(default_factory=lambda: np.empty(0))    # (iterations,)
    multipliers: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))  # (outer, m): lambda
    penalties: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))    # (outer, m): r


@dataclass(frozen=True)
class Result:
    """What every solver returns, whatever the method: one type to compare, save and plot.

    Every number is re-evaluated by the problem at ``h`` (:meth:`at`), so that two methods' results
    compare exactly alike.

    Attributes
    ----------
    method : str
        The method that produced it (``alcpso``, ``penalty``, ``sqp``, ``multistart``, ``recommended``).
    h : ndarray, shape (n,)
        The interval durations, in seconds.
    objective : float
        f(h) = K_T N sum(h) + alpha K_J sum of the squared jerk steps over h.
    total_time : float
        sum(h), in seconds.
    jerk_integral : float
        The jerk term without its weight: the integral of the squared jerk, summed over the joints.
    g : ndarray, shape (m,)
        Every constraint value, in its own unit (``constraint_names``); <= 0 is satisfied.
    max_violation : float
        max(0, max(g)).
    feasible : bool
        ``max_violation <= FEASIBILITY_TOL``.
    nit, nfev : int
        Iterations and objective evaluations (an exact value with its gradient counts 1 + n).
    wall_s : float
        Wall-clock time of the run, in seconds (the only field that differs between equal runs).
    seed : int or None
        Seed of every random choice of the run; None for a deterministic method.
    k_t, alpha : float
        The weighting and the elastic coefficient of the problem solved.
    message : str
        Why the run stopped, and the worst constraint when infeasible.
    history : History
        Convergence history.
    constraint_names : tuple of str
        Names of the entries of ``g``.
    energy : float or None
        The integral of the summed squared joint torques, N² m² s, when the problem has dynamics.

    Under scipy's names (``scipy.optimize.OptimizeResult``), for code written against ``minimize``:
    ``x`` is ``h``, ``fun`` is ``objective``, ``success`` is ``feasible``, ``status`` is 0 when
    feasible and 1 when the best point found violates a limit; ``message``, ``nit`` and ``nfev`` are
    the fields above.
    """

    method: str
    h: np.ndarray
    objective: float
    total_time: float
    jerk_integral: float
    g: np.ndarray
    max_violation: float
    feasible: bool
    nit: int
    nfev: int
    wall_s: float
    seed: int | None
    k_t: float
    alpha: float
    message: str
    history: History = field(default_factory=History)
    constraint_names: tuple[str, ...] = ()
    energy: float | None = None      # integral of the summed squared torques, N² m² s (with dynamics)

    @property
    def x(self) -> np.ndarray:
        return self.h

    @property
    def fun(self) -> float:
        return self.objective

    @property
    def success(self) -> bool:
        return self.feasible

    @property
    def status(self) -> int:
        return 0 if self.feasible else 1

    @classmethod
    def at(cls, problem: TimeJerkProblem, h, *, method: str, nit: int, nfev: int, wall_s: float,
           seed: int | None, message: str, history: History | None = None,
           tol: float = FEASIBILITY_TOL) -> Result:
        """The result at h, re-evaluated by the problem so that every method reports alike."""
        h = np.asarray(h, dtype=float).copy()
        e = problem.evaluate(h[None, :])
        mv = float(e.max_violation[0])
        feasible = mv <= tol
        if not feasible:
            worst = int(np.argmax(e.g[0]))
            message = (f"{message}; no feasible point found: max violation {mv:.3g} "
                       f"{problem.constraint_units[worst]} on {problem.constraint_names[worst]}")
        return cls(method=method, h=h, objective=float(e.objective[0]), total_time=float(e.total_time[0]),
                   jerk_integral=float(e.jerk_integral[0]), g=e.g[0].copy(), max_violation=mv,
                   feasible=feasible, nit=nit, nfev=nfev, wall_s=wall_s, seed=seed, k_t=problem.k_t,
                   alpha=problem.alpha, message=message, history=history or History(),
                   constraint_names=tuple(problem.constraint_names),
                   energy=None if e.energy is None else float(e.energy[0]))

    @property
    def worst_constraint(self) -> str:
        """The name of the constraint with the largest g (the most violated, or the closest to binding)."""
        return self.constraint_names[int(np.argmax(self.g))] if self.constraint_names else ""

    @property
    def rank(self) -> tuple[bool, float]:
        """This result's place in the one order of outcomes (see :func:`rank`)."""
        return rank(self.feasible, self.objective, self.max_violation)

    def record(self) -> dict:
        """The one flat, JSON-friendly view of a result: plain floats, ints and a list ``h``.

        Studies, fronts, saved runs and ``alcpso solve --json`` all start from this dict.
        """
        return {"method": self.method, "k_t": float(self.k_t), "alpha": float(self.alpha),
                "seed": None if self.seed is None else int(self.seed), "h": [float(v) for v in self.h],
                "objective": float(self.objective), "total_time": float(self.total_time),
                "jerk_integral": float(self.jerk_integral), "max_violation": float(self.max_violation),
                "feasible": bool(self.feasible), "nit": int(self.nit), "nfev": int(self.nfev),
                "wall_s": float(self.wall_s), "message": self.message,
                **({} if self.energy is None else {"energy": float(self.energy)})}


def rank(feasible: bool, objective: float, max_violation: float) -> tuple[bool, float]:
    """The one order of solver outcomes, as a sort key: feasible first, by the least objective; then
    the infeasible ones, by the least max violation.

    Examples
    --------
    >>> sorted([(False, 1.0, 0.3), (True, 9.0, 0.0), (True, 5.0, 0.0)], key=lambda r: rank(*r))
    [(True, 5.0, 0.0), (True, 9.0, 0.0), (False, 1.0, 0.3)]
    """
    return (not feasible, float(objective) if feasible else float(max_violation))


def gap_percent(f, best):
    """100 (f − best) / |best|, elementwise: how far above the best-known optimum, in percent.

    NaN where either is not finite or ``best`` is 0 (no reference); a float for scalars. It sits beside
    ``rank`` because reports, studies and benchmarks all measure results by it.

    Examples
    --------
    >>> from alcpso.solvers.result import gap_percent
    >>> gap_percent(101.0, 100.0), gap_percent([99.0, float("nan")], 100.0).tolist()
    (1.0, [-1.0, nan])
    """
    f, best = np.asarray(f, dtype=float), np.asarray(best, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        known = np.isfinite(f) & np.isfinite(best) & (best != 0)
        gap = np.where(known, 100.0 * (f - best) / np.abs(best), np.nan)
    return float(gap) if gap.ndim == 0 else gap
