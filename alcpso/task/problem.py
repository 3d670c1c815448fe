"""The time-jerk problem of paper eq. (1), evaluated for a whole swarm at once.

f(h) = K_T * N * sum(h) + alpha * K_J * sum_j sum_i (M_j,i+1 - M_j,i)^2 / h_i, K_J = 1 - K_T,
subject to, per joint j, max|v| <= V_j, max|a| <= A_j, max|jerk| <= J_j, and sum(h) <= T_m.
For a cubic spline these maxima are exact (velocity at the knots and at the interior extremum,
acceleration at the knots, jerk constant per interval), so feasibility holds for the whole curve.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..base.errors import InputError
from ..models import spline
from ..models.trajectory import Trajectory
from ..schema import MAX_MAGNITUDE, MIN_H, Environment, Limits
from . import limits
from .environment import check_alpha, check_k_t

# Spline values (knots x joints x rows) per block of ``evaluate``: arrays of at most 125 KiB, below
# glibc's default 128 KiB mmap threshold (592 rows for the paper's 3 joints and 9 knots).
BLOCK_ELEMENTS = 16000


def balanced_alpha(waypoints, limits: Limits) -> float:
    """``alpha = "auto"``: the alpha at which both terms of f are equal, N T_r = alpha J(T_r), at a reference
    T_r near the least time: the intervals shaped like the plan (each as long as its slowest joint's step
    |dq_j| / V_j, plus a floor; the shape of ``solvers.largescale.start_h``) or all equal, whichever meets
    the velocity, acceleration and jerk limits sooner when scaled (for a fixed shape v, a, jerk and the jerk
    integral go exactly as T^-1, T^-2, T^-3 and T^-5). Along that scaling f is N T_r (K_T c + K_J c^-5)
    for T = c T_r, least at c = (5 K_J / K_T)^(1/6): K_T = 0.5 near 1.3 T_r, 0.2 near 1.6 T_r, in any
    units. Balanced at T_m instead (as the suite's random tasks once were), K_T = 0.5 already wants
    1.31 T_m: every K_T below about 0.83 ended at T_m.
    """
    W = np.asarray(waypoints, dtype=float)
    n = W.shape[1] + 1
    V = np.asarray(limits.velocity_deg_s, float)[:, None]
    step = (np.abs(np.diff(W, axis=1)) / V).max(axis=0)
    plan = np.concatenate([[step[0] / 2, step[0] / 2], step[1:-1], [step[-1] / 2, step[-1] / 2]])
    plan = plan + 0.1 * plan.mean() + 1e-12
    H = np.stack([np.full(n, 1.0 / n), plan / plan.sum()])                  # two shapes, 1 s in all
    peak_v, peak_a, peak_j, jerk = spline.solve(H, W).extrema()
    T = np.maximum.reduce([(peak_v / np.asarray(limits.velocity_deg_s)).max(axis=1),
                           np.sqrt((peak_a / np.asarray(limits.acceleration_deg_s2)).max(axis=1)),
                           np.cbrt((peak_j / np.asarray(limits.jerk_deg_s3)).max(axis=1))])
    k = int(np.argmin(T))
    if not (jerk[k] > 0 and T[k] > 0):         # a task that does not move: the jerk term is zero anyway
        return 1.0
    return float(min(W.shape[0] * T[k] ** 6 / jerk[k], MAX_MAGNITUDE))


def check_ends(ends, lim: Limits, joints: int) -> spline.Ends | None:
    """The start and end states, each within its joint's velocity and acceleration limit; None at rest."""
    names = ("start velocity", "start acceleration", "end velocity", "end acceleration")
    keys = ("start_velocity_deg_s", "start_acceleration_deg_s2", "end_velocity_deg_s", "end_acceleration_deg_s2")
    bounds = (lim.velocity_deg_s, lim.acceleration_deg_s2, lim.velocity_deg_s, lim.acceleration_deg_s2)
    values = (ends.v0, ends.a0, ends.v1, ends.a1)
    for name, key, x, bound in zip(names, keys, values, bounds):
        x = np.asarray(x, dtype=float)
        if x.shape != (joints,) or not np.all(np.isfinite(x)):
            raise InputError(f"[waypoints] {key} needs {joints} finite values, one per joint, got {x.tolist()}")
        over = np.abs(x) > np.asarray(bound, float)
        if over.any():
            j = int(np.argmax(over))
            raise InputError(f"[waypoints] {key}: the {name} of joint {j + 1}, {x[j]:g}, is beyond its limit "
                             f"{bound[j]:g}: no plan can start or end so")
    out = spline.Ends(*(np.asarray(x, dtype=float).copy() for x in values))
    return None if out.at_rest else out


def alpha_of(env: Environment) -> float:
    """The environment's alpha: [objective] alpha, or balanced on its own plan points (``"auto"``)."""
    if env.objective.alpha is not None:
        return env.objective.alpha
    from .waypoints import plan_points

    return balanced_alpha(plan_points(env), env.limits)


@dataclass(frozen=True)
class Evaluation:
    """Objective, constraints and the objective's two parts for a batch of P interval vectors."""

    objective: np.ndarray      # (P,)
    g: np.ndarray              # (P, 3N + 1), feasible where g <= 0
    total_time: np.ndarray     # (P,)
    jerk_integral: np.ndarray  # (P,)
    energy: np.ndarray | None = None   # (P,) integral of the summed squared torques, N² m² s (with dynamics)

    @property
    def max_violation(self) -> np.ndarray:
        """(P,) max(0, max_j g_j), in the constraint's own units."""
        return np.maximum(self.g.max(axis=1), 0.0)


@dataclass(frozen=True)
class Smooth:
    """The objective and the unrolled smooth constraints (>= 0 feasible) of a batch, with Jacobians."""

    f: np.ndarray                   # (P,)
    c: np.ndarray                   # (P, m)
    df: np.ndarray | None = None    # (P, n)
    dc: np.ndarray | None = None    # (P, m, n)


@dataclass(frozen=True)
class TimeJerkProblem:
    """Plan points, limits and weights; ``evaluate(H)`` for H of shape (P, n)."""

    waypoints: np.ndarray   # (N, K) plan points, degrees
    limits: Limits
    alpha: float
    k_t: float
    dynamics: object | None = None   # alcpso.models.dynamics.ArmDynamics: torque limits and energy need it
    k_e: float = 0.0                 # weight of the energy integral in the objective
    ends: spline.Ends | None = None  # the start and end states (v0, a0, v1, a1 per joint, deg/s, deg/s²); None: rest
    families: tuple = field(init=False, repr=False, compare=False)   # alcpso.task.limits: g's columns, in order

    def __post_init__(self):
        w = np.array(self.waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] < 2:
            raise InputError(f"waypoints must be (joints, plan points) with at least 2 points, got shape {w.shape}")
        if not np.all(np.isfinite(w)):
            raise InputError("waypoints must be finite (found NaN or infinity)")
        w.setflags(write=False)
        object.__setattr__(self, "waypoints", w)
        object.__setattr__(self, "k_t", check_k_t(self.k_t, "k_t"))
        object.__setattr__(self, "alpha", check_alpha(self.alpha, "alpha"))
        if np.abs(w).max() > MAX_MAGNITUDE:
            raise InputError(f"waypoints must be at most {MAX_MAGNITUDE:g} degrees in magnitude")
        if len(self.limits.velocity_deg_s) != w.shape[0]:
            raise InputError(f"limits are given for {len(self.limits.velocity_deg_s)} joints, "
                             f"waypoints have {w.shape[0]}")
        if not (np.isfinite(self.k_e) and 0.0 <= self.k_e <= MAX_MAGNITUDE):
            raise InputError(f"k_e must be a number in [0, {MAX_MAGNITUDE:g}], got {self.k_e!r}")
        torque, rate = self.limits.torque_nm, self.limits.torque_rate_nm_s
        if (torque is not None or rate is not None or self.k_e > 0) and self.dynamics is None:
            raise InputError("torque_nm, torque_rate_nm_s and k_e need the robot's dynamics (a URDF arm with inertias)")
        for key, values in (("torque_nm", torque), ("torque_rate_nm_s", rate)):
            if values is not None and len(values) != w.shape[0]:
                raise InputError(f"{key} has {len(values)} values, waypoints have {w.shape[0]} joints")
        if self.limits.position_deg is not None:
            ranges = np.asarray(self.limits.position_deg, float)
            if ranges.shape != (w.shape[0], 2):
                raise InputError(f"position_deg has {len(self.limits.position_deg)} ranges, waypoints have "
                                 f"{w.shape[0]} joints")
            over = np.maximum(w - ranges[:, 1:], ranges[:, :1] - w)
            j, k = np.unravel_index(int(np.argmax(over)), over.shape)
            if over[j, k] > 0:      # no timing can help: the spline passes through every plan point
                raise InputError(f"plan point {k + 1} of joint {j + 1} is {w[j, k]:.6g} deg, outside its range "
                                 f"[{ranges[j, 0]:.6g}, {ranges[j, 1]:.6g}] deg ([limits] position_deg)")
        if self.ends is not None:
            object.__setattr__(self, "ends", check_ends(self.ends, self.limits, w.shape[0]))
        object.__setattr__(self, "families", tuple(limits.families(self)))

    @property
    def torque_limited(self) -> bool:
        """Whether the torques are a constraint family of this problem."""
        return self.limits.torque_nm is not None

    @classmethod
    def from_environment(cls, env: Environment, k_t: float | None = None,
                         alpha: float | None = None, waypoints=None) -> TimeJerkProblem:
        """The problem of an environment; K_T defaults to the first weighting of [objective] k_t.

        ``waypoints`` (joints, points) in degrees replaces the environment's plan points (a path
        tolerance's refinement places its own), with everything else, dynamics included, the same.
        """
        from .waypoints import plan_points  # here, so that `import alcpso` does not load scipy

        dyn = None
        if env.limits.torque_nm is not None or env.limits.torque_rate_nm_s is not None or env.objective.k_e > 0:
            from ..models.dynamics import from_environment as dynamics_of

            dyn = dynamics_of(env.robot)
        W = plan_points(env) if waypoints is None else waypoints
        if alpha is None:
            alpha = env.objective.alpha if env.objective.alpha is not None else balanced_alpha(W, env.limits)
        ends = env.waypoints.ends
        if ends is not None:                # a key left out is at rest; check_ends checks the lengths given
            ends = spline.Ends(*(np.zeros(np.shape(W)[0]) if x is None else np.asarray(x, dtype=float) for x in ends))
        return cls(W, env.limits, alpha, env.objective.k_t[0] if k_t is None else k_t, dyn, env.objective.k_e, ends)

    @property
    def joints(self) -> int:
        return self.waypoints.shape[0]

    @property
    def intervals(self) -> int:
        """n: plan points + 1 (the two virtual knots add two knots, one interval each)."""
        return self.waypoints.shape[1] + 1

    @property
    def constraint_names(self) -> list[str]:
        """The name of every column of g, family by family."""
        return [name for cols in self._columns for name in cols.names]

    @property
    def constraint_units(self) -> list[str]:
        return [cols.unit for cols in self._columns for _ in cols.names]

    @property
    def constraint_limits(self) -> np.ndarray:
        """The limit of every column of g, in its unit (the scale of each constraint)."""
        return np.array([v for cols in self._columns for v in cols.limits], dtype=float)

    @property
    def _columns(self) -> list[limits.Columns]:
        return [family.columns(self) for family in self.families]

    def uniform_start(self) -> np.ndarray:
        """h_i = T_m / n, the paper's initial trajectory (Table 2, "Initial")."""
        return np.full(self.intervals, self.limits.total_time_s / self.intervals)

    def check_h(self, H) -> np.ndarray:
        """H as a float (P, n) array; a user's mistake raises InputError naming what is wrong."""
        H = np.asarray(H, dtype=float)
        if H.ndim == 1:
            H = H[None, :]
        if H.ndim != 2 or H.shape[1] != self.intervals:
            got = H.shape[1] if H.ndim == 2 else H.shape
            raise InputError(f"h needs {self.intervals} values, one per interval ({self.waypoints.shape[1]} "
                             f"plan points and 2 virtual knots make {self.intervals + 1} knots), got {got}")
        ok = (H >= MIN_H) & (H <= MAX_MAGNITUDE)          # False for NaN too
        if not ok.all():
            bad = H[~ok][0]
            raise InputError(f"h must lie in [{MIN_H:g}, {MAX_MAGNITUDE:g}] s everywhere, got {bad:g}")
        return H

    def knots(self, H) -> spline.Knots:
        return spline.solve(self.check_h(H), self.waypoints, self.ends)

    def evaluate(self, H) -> Evaluation:
        """Objective, constraints and parts for every row of H (one spline solve per block of rows).

        A large batch goes in balanced blocks of at most ``BLOCK_ELEMENTS`` spline values: each
        block's temporaries stay in cache and come from the heap, where those of a whole swarm of
        thousands would each be a fresh mmap and pay a page fault per page (``make bench`` measures
        the difference: reports/benchmarks.md). Rows are independent, so the blocks give the same
        bits as one solve.

        Parameters
        ----------
        H : array_like, (P, n) or (n,)
            Interval vectors, seconds; each h_i in [MIN_H, MAX_MAGNITUDE].

        Returns
        -------
        Evaluation
            ``objective`` (P,), ``g`` (P, 3N + 1) feasible where <= 0 (per joint velocity, then
            acceleration, then jerk, then the total time), ``total_time`` and ``jerk_integral`` (P,).

        Examples
        --------
        >>> import alcpso
        >>> p = alcpso.TimeJerkProblem.from_environment(alcpso.load(), k_t=1.0)
        >>> e = p.evaluate(p.uniform_start())
        >>> float(e.total_time[0]), round(float(e.jerk_integral[0]), 4), bool(e.max_violation[0] == 0)
        (60.0, 0.112, True)
        """
        H = self.check_h(H)
        P, rows = H.shape[0], self.block_rows(H.shape[0])
        if rows >= P:
            return self._evaluate(H)
        parts = [self._evaluate(H[i:i + rows]) for i in range(0, P, rows)]
        return Evaluation(*(None if getattr(parts[0], name) is None else
                            np.concatenate([getattr(e, name) for e in parts])
                            for name in ("objective", "g", "total_time", "jerk_integral", "energy")))

    def block_rows(self, P: int) -> int:
        """Rows per block of ``evaluate`` for a batch of P: balanced blocks of at most BLOCK_ELEMENTS."""
        blocks = max(1, -(-P * (self.intervals + 1) * self.joints // BLOCK_ELEMENTS))   # ceil
        return -(-P // blocks)

    def _evaluate(self, H: np.ndarray) -> Evaluation:
        b = limits.Batch(self, H, spline.solve(H, self.waypoints, self.ends))
        objective = self.k_t * self.joints * b.total + self.alpha * (1.0 - self.k_t) * b.extrema[3]
        g, parts = [], {}
        for family in self.families:
            term = family.objective(b)
            if term is not None:
                objective = objective + term
            cols = family.check(b)
            if cols is not None:
                g.append(cols)
            if family.part is not None:
                parts[family.part] = family.part_value(b)
        return Evaluation(objective, np.concatenate(g, axis=1), b.total, b.extrema[3], **parts)

    def smooth(self, H, jacobian: bool = False) -> Smooth:
        """The objective and every constraint as smooth pieces, for SQP; exact Jacobians on request.

        Each family gives its rows (``alcpso.task.limits``): each maximum of ``evaluate`` unrolled into its
        pieces, divided by its limit and read "1 - x^2 >= 0". The Jacobians are exact, through
        ``spline.tangent`` (one more batched tridiagonal solve with n right-hand sides), not finite
        differences.

        Parameters
        ----------
        H : (P, n) or (n,) array
            Interval vectors.
        jacobian : bool
            Also return df (P, n) and dc (P, m, n).

        Returns
        -------
        Smooth
            f (P,), c (P, m), and df, dc when asked.

        Examples
        --------
        >>> from alcpso.task import environment
        >>> p = TimeJerkProblem.from_environment(environment.load(), k_t=0.5)
        >>> s = p.smooth(p.uniform_start(), jacobian=True)
        >>> s.c.shape, s.dc.shape
        ((1, 91), (1, 91, 8))
        """
        b = limits.Batch.of(self, self.check_h(H), jacobian)
        h, dM = b.h, b.pieces[4]
        kj = self.alpha * (1.0 - self.k_t)
        f = self.k_t * self.joints * b.total + kj * (dM * dM / h).sum(axis=(1, 2))
        df = None
        if jacobian:
            hh, ddM = h[..., None], b.dpieces[2]
            djerk_int = (2.0 * dM[..., None] * ddM / hh - ((dM * dM) / (h * h))[..., None] * b.unit).sum(axis=(1, 2))
            df = self.k_t * self.joints + kj * djerk_int
        c, dc = [], []
        for family in self.families:
            term = family.smooth_objective(b)
            if term is not None:
                f = f + term[0]
                df = df + term[1] if jacobian else None
            rows = family.smooth(b)
            if rows is not None:
                c.append(rows[0])
                dc.append(rows[1])
        c = np.concatenate(c, axis=1)
        return Smooth(f, c) if not jacobian else Smooth(f, c, df, np.concatenate(dc, axis=1))

    def trajectory(self, h):
        """The solved spline for one interval vector, callable at any times."""
        return Trajectory.from_knots(self.knots(h), 0)
