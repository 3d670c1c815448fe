"""The limit families of the time-jerk problem: each family is defined once, here, for every solver path.

A family (velocity, acceleration, jerk, total time, joint position, torque, torque rate, the energy term)
is one class that gives, from one place, what each algorithm asks of it, as a constraint kind is one
class in toppra's ``constraint/`` package:

- ``check(batch)``: its exact columns of g (P, m), <= 0 feasible, in its own unit, for
  ``TimeJerkProblem.evaluate``; ``objective(batch)``, its term of f, if it has one;
- ``smooth(batch)``: its smooth rows c >= 0 for SLSQP, with their exact Jacobian in h when the batch
  carries the spline's tangents;
- ``sparse(nlp)``: its variables, bounds and rows of the large-scale NLP (``solvers.largescale``), with
  their exact first and second derivatives (a :class:`Part`).

``evaluate``, ``smooth`` and the NLP are assembled from ``TimeJerkProblem.families`` and never name a
family; a new family is one more class in this package and one more entry of :func:`families`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ...models import spline


@dataclass(frozen=True)
class Columns:
    """The columns of g that one family checks: their names, their unit and their limits."""

    names: tuple[str, ...]
    unit: str
    limits: tuple[float, ...] = ()


class Family:
    """A kind of limit (or a term of the objective) and its three views; see the module docstring.

    ``part`` names the field of ``Evaluation`` that reports the family's own value (``part_value``);
    ``sampled`` says that its NLP rows hold at samples of each interval (``Nlp.torque_samples``), not
    everywhere; ``sparse_exact`` False that they are a sufficient hull of the exact limit (the joint
    ranges), so that an answer pressed against them may still gain on the exact rows of ``smooth``.
    """

    part: str | None = None
    sampled = False
    sparse_exact = True          # False: the NLP rows are sufficient only (a hull), the check is exact

    def part_value(self, batch: Batch) -> np.ndarray | None:
        return None

    def columns(self, problem) -> Columns:
        return Columns((), "", ())

    def check(self, batch: Batch) -> np.ndarray | None:
        """g's columns of this family, (P, m), <= 0 where the limit holds; None for a pure objective term."""
        return None

    def objective(self, batch: Batch) -> np.ndarray | None:
        """This family's term of f, (P,), or None."""
        return None

    def smooth(self, batch: Batch):
        """(c (P, r) >= 0 feasible, dc (P, r, n) or None), or None when the family adds no rows."""
        return None

    def smooth_objective(self, batch: Batch):
        """(f (P,), df (P, n) or None) of this family's objective term, or None."""
        return None

    def sparse(self, nlp) -> Part | None:
        """This family's part of the large-scale NLP, or None when it is not there."""
        return None


class Part:
    """A family's share of the large-scale NLP: its variables and rows (allocated on the NLP when the part
    is made), their bounds, values and exact first and second derivatives.

    Values and derivatives are given at a ``State`` (the NLP's unpacked point); derivatives are lists of
    (rows, cols, values) terms whose index arrays do not depend on the point (an index of -1 is a fixed
    value and drops the entry).
    """

    def start(self, nlp, knots, x: np.ndarray) -> None:
        """Fill this part's own variables of the start x from the spline ``knots`` (one row)."""

    def constraints(self, nlp, s, out: np.ndarray) -> None:
        """Write this part's rows of g at the state s into ``out``."""

    def jacobian(self, nlp, s) -> list:
        return []

    def hessian(self, nlp, s, sigma: float, lam: np.ndarray) -> list:
        """Terms of the Hessian of sigma f + lam' g contributed by this part (either triangle)."""
        return []

    def objective(self, nlp, s) -> float:
        return 0.0

    def gradient(self, nlp, s, out: np.ndarray) -> None:
        """Add this part's gradient of f into ``out``."""


class Batch:
    """One batch of interval vectors H (P, n) and what the families read of it, each computed once.

    ``jacobian`` batches carry the spline's tangents along the n unit directions of h (``spline.tangent``),
    from which the smooth rows' derivatives follow.
    """

    def __init__(self, problem, H: np.ndarray, knots: spline.Knots, tangents=None):
        self.problem, self.H, self.knots = problem, H, knots
        self.jacobian = tangents is not None
        if tangents is not None:
            dqk, dMk = tangents
            self.dq, self.dMd = dqk.transpose(3, 2, 1, 0), dMk.transpose(3, 2, 1, 0)   # (P, N, knots, n)

    @classmethod
    def of(cls, problem, H: np.ndarray, jacobian: bool = False) -> Batch:
        """The batch of H as the smooth rows need it (with tangents when ``jacobian``)."""
        W, ends = problem.waypoints, problem.ends
        if jacobian:
            k, dqk, dMk = spline.tangent(H, W, ends=ends)
            return cls(problem, H, k, (dqk, dMk))
        k = spline.solve_single(H, W, ends) if H.shape[0] == 1 else spline.solve(H, W, ends)
        return cls(problem, H, k)

    @property
    def P(self) -> int:
        return self.H.shape[0]

    @property
    def n(self) -> int:
        return self.H.shape[1]

    @cached_property
    def total(self) -> np.ndarray:
        """(P,) sum of h."""
        return self.H.sum(axis=1)

    @cached_property
    def extrema(self):
        """max|v|, max|a|, max|jerk| per joint (P, N) and the jerk integral (P,), in one fused pass."""
        return self.knots.extrema()

    # The smooth pieces, (P, N, knots or intervals), and their derivatives along h (last axis n).
    @cached_property
    def h(self) -> np.ndarray:
        return self.H[:, None, :]

    @cached_property
    def pieces(self):
        """q, M, M0, M1, dM, v0 (left-end velocities), s_raw (the unclamped vertex) and s (clamped)."""
        h, q, M = self.h, self.knots.q, self.knots.M
        M0, M1 = M[..., :-1], M[..., 1:]
        dM = M1 - M0
        v0 = (q[..., 1:] - q[..., :-1]) / h - h * (2.0 * M0 + M1) / 6.0
        with np.errstate(divide="ignore", invalid="ignore"):
            s_raw = np.where(dM != 0.0, -h * M0 / dM, 0.0)
        return q, M, M0, M1, dM, v0, s_raw, np.clip(s_raw, 0.0, h)

    @cached_property
    def unit(self) -> np.ndarray:
        """d h_i / d h_k, (1, 1, n, n)."""
        return np.eye(self.n)[None, None, :, :]

    @cached_property
    def dpieces(self):
        """dM0, dM1, ddM and dv0 along the n unit directions: (P, N, intervals, n) each."""
        q, M, M0, M1, dM, v0, *_ = self.pieces
        h, e, dq, dMd = self.h, self.unit, self.dq, self.dMd
        hh = h[..., None]
        dM0, dM1 = dMd[..., :-1, :], dMd[..., 1:, :]
        dv0 = ((dq[..., 1:, :] - dq[..., :-1, :]) / hh - ((q[..., 1:] - q[..., :-1]) / (h * h))[..., None] * e
               - ((2.0 * M0 + M1) / 6.0)[..., None] * e - hh * (2.0 * dM0 + dM1) / 6.0)
        return dM0, dM1, dM1 - dM0, dv0

    @cached_property
    def torques(self):
        """(tau, energy, dtau, denergy) of the torque samples (``torques.sample``), derivatives if asked."""
        from .. import torques

        p = self.problem
        tangents = (self.dq, self.dMd) if self.jacobian else None
        return torques.sample(p.dynamics, self.knots, self.H, p.waypoints[:, -1], tangents)

    @cached_property
    def torque_rates(self) -> np.ndarray:
        """dτ/dt at the samples of ``torques.rates``, (P, n, S + 1, N) N m/s."""
        from .. import torques

        return torques.rates(self.problem.dynamics, self.knots, self.H, torques.points(self.n))


def unit_rows(x: np.ndarray, dx: np.ndarray | None):
    """Rows 1 - x^2 >= 0 (both signs of |x| <= 1 in one smooth row) and their Jacobian from dx."""
    c = 1.0 - x * x
    return c, (None if dx is None else -2.0 * x[..., None] * dx)


def covered(problem, h: np.ndarray, tol: float) -> bool:
    """Whether h holds every sampled family's rows at its own samples (the smooth rows, SLSQP's) to tol: the
    screen's problem is the same with fewer of those rows, so its optimum, where it holds them all, is
    the full problem's optimum too, and the full solve would only find it again. On the Panda's rectangle
    with Franka's torque-rate limit (binding at the knots, where both sample sets have a point) that saved
    the full solve of 21 iterations, 0.9 s, in each round."""
    b = Batch.of(problem, h[None])
    for family in problem.families:
        rows = family.smooth(b) if family.sampled else None
        if rows is not None and rows[0].min() < -tol:
            return False
    return True


def sampled_peak(problem, g: np.ndarray) -> float:
    """The largest value over limit among the columns of g of the sampled families (0 if none)."""
    peak, at = 0.0, 0
    for family in problem.families:
        cols = family.columns(problem)
        k = len(cols.names)
        if family.sampled and k:
            lim = np.asarray(cols.limits, float)
            peak = max(peak, float(((g[at:at + k] + lim) / lim).max()))
        at += k
    return peak


def families(problem) -> list[Family]:
    """The families of a problem, in the order of g's columns and of the smooth rows."""
    from .kinematic import Acceleration, Jerk, TotalTime, Velocity

    out = [Velocity(), Acceleration(), Jerk(), TotalTime()]
    if problem.limits.bounded_joints:
        from .position import Position

        out.append(Position(problem))
    if problem.dynamics is not None:
        from .dynamic import Energy, Torque, TorqueRate

        if problem.limits.torque_nm is not None:
            out.append(Torque())
        if problem.limits.torque_rate_nm_s is not None:
            out.append(TorqueRate())
        out.append(Energy())
    return out
