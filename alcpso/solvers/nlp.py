"""The sparse NLP of the large-scale path: the spline as variables and rows, every limit from its family.

Variables: the n durations h; per joint the knot velocities v and accelerations M (fixed at both ends: zero
at rest, else the problem's start and end states) and
the two virtual knot positions; then whatever each limit family adds (``alcpso.task.limits``: the velocity's
angles, the total time's running sums). Rows, per interval and joint, the spline itself:
q_{i+1} - q_i - h v_i - h^2 (2 M_i + M_{i+1}) / 6 = 0 and v_{i+1} - v_i - h (M_i + M_{i+1}) / 2 = 0; then
each family's rows. Every row touches one interval (or two neighbouring knots), so a sparse
interior-point method does O(n) work per iteration where dense SLSQP on h alone does O(n^3).

Values and exact first and second derivatives are numpy; the patterns of the Jacobian and of the
Hessian's upper triangle are fixed when the NLP is built (CSC, duplicates summed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..models import spline
from ..schema import MIN_H
from ..task.problem import TimeJerkProblem


class Unsupported(Exception):
    """A family of the problem has no rows on the large-scale path."""


@dataclass(frozen=True)
class State:
    """The NLP's point x unpacked: h (n,), and M, v, q (N, n + 1) with the fixed values filled in."""

    x: np.ndarray
    h: np.ndarray
    M: np.ndarray
    v: np.ndarray
    q: np.ndarray


def _csc(rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int], upper: bool = False):
    """The CSC pattern of the entries (rows, cols), an index of -1 dropping the entry: (kept mask, the
    slot of each kept entry, number of slots, colind, row); duplicates share a slot (they add up)."""
    keep = (rows >= 0) & (cols >= 0)
    r, c = rows[keep], cols[keep]
    if upper:
        r, c = np.minimum(r, c), np.maximum(r, c)
    uniq, slot = np.unique(c.astype(np.int64) * shape[0] + r, return_inverse=True)
    colind = np.searchsorted(uniq // shape[0], np.arange(shape[1] + 1))
    return keep, slot, uniq.size, colind, uniq % shape[0]


def _flatten(terms, structure: bool, layout: list | None = None):
    """Concatenate (rows, cols, values) terms; the index arrays only when ``structure`` (they are fixed).

    Every term's values are broadcast to its index arrays' shape into one preallocated vector. The
    shapes do not depend on the point: ``layout`` (the shapes of the structure's call, kept by the
    caller) spares working them out at every call, which was a fifth of the paper's IPOPT callbacks.
    """
    shapes = layout if layout is not None else [np.broadcast(r, c).shape for r, c, _ in terms]
    sizes = [math.prod(shape) for shape in shapes]
    values = np.empty(sum(sizes))
    at = 0
    for (_, _, v), shape, size in zip(terms, shapes, sizes):
        values[at:at + size].reshape(shape)[...] = v
        at += size
    if not structure:
        return None, None, values, shapes
    rows = np.concatenate([np.broadcast_to(r, shape).ravel() for (r, _, _), shape in zip(terms, shapes)])
    cols = np.concatenate([np.broadcast_to(c, shape).ravel() for (_, c, _), shape in zip(terms, shapes)])
    return rows, cols, values, shapes


class Nlp:
    """The NLP of one task: its variables' layout, bounds, and values and exact derivatives in numpy.

    Index arrays map (joint, knot) or (joint, interval) to a variable or a row; -1 marks a fixed value
    (the zero end velocities and accelerations, the plan points). ``margin`` shrinks every limit
    (relative) inside the NLP; ``torque_samples`` is the torque family's samples per interval.

    Raises
    ------
    Unsupported
        A family of the problem has no part on this path.
    """

    def __init__(self, problem: TimeJerkProblem, margin: float, torque_samples: int | None = None):
        from ..task.torques import points

        W = problem.waypoints
        self.torque_samples = points(W.shape[1] + 1) if torque_samples is None else int(torque_samples)
        N, K = W.shape
        n = K + 1
        self.problem, self.W, self.N, self.n, self.shrink = problem, W, N, n, 1.0 - margin
        self.kt, self.kj = problem.k_t, problem.alpha * (1.0 - problem.k_t)
        self.nx = self.ng = 0
        self._xb, self._gb = [], []
        self.shared = {}                   # what two families' parts share (one torque sampling)
        self._last = None                  # the last State (see state)
        self.ih = self.variables((n,), (0,), MIN_H, np.inf)
        self.ih_grid = np.broadcast_to(self.ih, (N, n))
        self.iM, self.iv, self.iq = (np.full((N, n + 1), -1) for _ in range(3))
        # the fixed end values of v and M: zero at rest, else the problem's start and end states
        self.M_fixed, self.v_fixed = np.zeros((N, n + 1)), np.zeros((N, n + 1))
        if problem.ends is not None:
            e = problem.ends
            self.M_fixed[:, 0], self.M_fixed[:, n], self.v_fixed[:, 0], self.v_fixed[:, n] = e.a0, e.a1, e.v0, e.v1
        self.iM[:, 1:-1] = self.variables((n - 1, N), (1, 0))
        self.iv[:, 1:-1] = self.variables((n - 1, N), (1, 0))
        self.iq[:, [1, n - 1]] = self.variables((2, N), (1, 0))
        self.r_pos = self.rows((n, N), (1, 0), 0.0, 0.0)
        self.r_vel = self.rows((n, N), (1, 0), 0.0, 0.0)
        self.parts = []
        for family in problem.families:
            part = family.sparse(self)
            if part is None:
                raise Unsupported(f"{type(family).__name__.lower()} has no rows on the large-scale path")
            self.parts.append(part)
        self.lbx, self.ubx = np.full(self.nx, -np.inf), np.full(self.nx, np.inf)
        for idx, lo, hi in self._xb:
            self.lbx[idx], self.ubx[idx] = lo, hi
        self.lbg, self.ubg = np.empty(self.ng), np.empty(self.ng)
        for idx, lo, hi in self._gb:
            self.lbg[idx], self.ubg[idx] = lo, hi
        rows, cols, _, self._jac_layout = self._jacobian_terms(self._blank(), structure=True)
        self.jac_keep, self.jac_slot, self.jac_nnz, self.jac_colind, self.jac_row = _csc(
            rows, cols, (self.ng, self.nx))
        rows, cols, _, self._hess_layout = self._hessian_terms(self._blank(), 1.0, np.ones(self.ng), structure=True)
        self.hess_keep, self.hess_slot, self.hess_nnz, self.hess_colind, self.hess_row = _csc(
            rows, cols, (self.nx, self.nx), upper=True)

    # Layout: what a family's part calls while it is made.
    def variables(self, shape, order, lo=-np.inf, hi=np.inf) -> np.ndarray:
        """A block of new variables, indexed as ``shape`` transposed by ``order``, within [lo, hi]."""
        count = int(np.prod(shape))
        idx = self.nx + np.arange(count).reshape(shape).transpose(order)
        self.nx += count
        self._xb.append((idx, lo, hi))
        return idx

    def rows(self, shape, order, lo, hi) -> np.ndarray:
        """A block of new rows lo <= g <= hi, indexed as ``shape`` transposed by ``order``."""
        count = int(np.prod(shape))
        idx = self.ng + np.arange(count).reshape(shape).transpose(order)
        self.ng += count
        self._gb.append((idx, lo, hi))
        return idx

    def bound(self, idx, lo, hi) -> None:
        """Bounds on variables that exist already (applied after those they were made with)."""
        self._xb.append((idx, lo, hi))

    def _blank(self) -> np.ndarray:
        x = np.zeros(self.nx)
        x[self.ih] = 1.0
        return x

    def state(self, x: np.ndarray) -> State:
        """The point unpacked; kept for the next call at the same x (IPOPT asks for f, g and their
        derivatives at one point in turn)."""
        last = self._last
        if last is not None and np.array_equal(last.x, x):
            return last
        x = np.array(x, dtype=float)          # a copy: the caller's buffer may be reused
        N, n = self.N, self.n
        M = np.where(self.iM >= 0, x[self.iM], self.M_fixed)
        v = np.where(self.iv >= 0, x[self.iv], self.v_fixed)
        q = np.empty((N, n + 1))
        q[:, 0], q[:, 2:n - 1], q[:, n] = self.W[:, 0], self.W[:, 1:-1], self.W[:, -1]
        q[:, [1, n - 1]] = x[self.iq[:, [1, n - 1]]]
        self._last = State(x, x[self.ih], M, v, q)
        return self._last

    def objective(self, x: np.ndarray) -> float:
        s = self.state(x)
        d = np.diff(s.M, axis=1)
        return float(self.kt * self.N * s.h.sum() + self.kj * (d * d / s.h).sum()
                     + sum(part.objective(self, s) for part in self.parts))

    def gradient(self, x: np.ndarray) -> np.ndarray:
        s = self.state(x)
        h, M = s.h, s.M
        d = np.diff(M, axis=1)
        out = np.zeros(self.nx)
        out[self.ih] = self.kt * self.N - self.kj * (d * d).sum(axis=0) / (h * h)
        t = 2.0 * self.kj * d / h
        gM = np.zeros_like(M)
        gM[:, 1:] += t
        gM[:, :-1] -= t
        inside = self.iM >= 0
        out[self.iM[inside]] = gM[inside]
        for part in self.parts:
            part.gradient(self, s, out)
        return out

    def constraints(self, x: np.ndarray) -> np.ndarray:
        s = self.state(x)
        h, M, v, q = s.h, s.M, s.v, s.q
        M0, M1, v0 = M[:, :-1], M[:, 1:], v[:, :-1]
        out = np.empty(self.ng)
        out[self.r_pos] = q[:, 1:] - q[:, :-1] - h * v0 - h * h * (2 * M0 + M1) / 6
        out[self.r_vel] = v[:, 1:] - v0 - h * (M0 + M1) / 2
        for part in self.parts:
            part.constraints(self, s, out)
        return out

    def _jacobian_terms(self, x: np.ndarray, structure: bool = False):
        """The Jacobian's entries as (rows, cols, values), concatenated in one fixed order."""
        s = self.state(x)
        h, M, v = s.h, s.M, s.v
        M0, M1, v0 = M[:, :-1], M[:, 1:], v[:, :-1]
        iM0, iM1, iv0, iv1 = self.iM[:, :-1], self.iM[:, 1:], self.iv[:, :-1], self.iv[:, 1:]
        ih = self.ih_grid
        terms = [(self.r_pos, self.iq[:, 1:], 1.0), (self.r_pos, self.iq[:, :-1], -1.0),
                 (self.r_pos, ih, -v0 - h * (2 * M0 + M1) / 3), (self.r_pos, iv0, -h),
                 (self.r_pos, iM0, -h * h / 3), (self.r_pos, iM1, -h * h / 6),
                 (self.r_vel, iv1, 1.0), (self.r_vel, iv0, -1.0), (self.r_vel, ih, -(M0 + M1) / 2),
                 (self.r_vel, iM0, -h / 2), (self.r_vel, iM1, -h / 2)]
        for part in self.parts:
            terms += part.jacobian(self, s)
        return _flatten(terms, structure, None if structure else self._jac_layout)

    def _hessian_terms(self, x: np.ndarray, sigma: float, lam: np.ndarray, structure: bool = False):
        """The Hessian of sigma f + lam' g as (rows, cols, values), either triangle, in one fixed order."""
        s = self.state(x)
        h, M = s.h, s.M
        M0, M1 = M[:, :-1], M[:, 1:]
        d = M1 - M0
        iM0, iM1, iv0 = self.iM[:, :-1], self.iM[:, 1:], self.iv[:, :-1]
        ih = self.ih_grid
        w = sigma * self.kj * 2.0                      # d^2/h: [2/h, -2d/h^2; -2d/h^2, 2d^2/h^3] in (d, h)
        lp, lv = lam[self.r_pos], lam[self.r_vel]
        terms = [(iM1, iM1, w / h), (iM0, iM0, w / h), (iM0, iM1, -w / h),
                 (iM1, ih, -w * d / h ** 2), (iM0, ih, w * d / h ** 2), (ih, ih, w * d * d / h ** 3),
                 (ih, ih, -lp * (2 * M0 + M1) / 3), (ih, iv0, -lp), (ih, iM0, -lp * 2 * h / 3),
                 (ih, iM1, -lp * h / 3), (ih, iM0, -lv / 2), (ih, iM1, -lv / 2)]
        for part in self.parts:
            terms += part.hessian(self, s, sigma, lam)
        return _flatten(terms, structure, None if structure else self._hess_layout)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """The Jacobian's nonzeros in its CSC order."""
        return np.bincount(self.jac_slot, self._jacobian_terms(x)[2][self.jac_keep], self.jac_nnz)

    def hessian(self, x: np.ndarray, sigma: float, lam: np.ndarray) -> np.ndarray:
        """The upper triangle's nonzeros of the Lagrangian's Hessian in its CSC order."""
        return np.bincount(self.hess_slot, self._hessian_terms(x, sigma, lam)[2][self.hess_keep], self.hess_nnz)

    def x0(self, h0: np.ndarray) -> np.ndarray:
        """The NLP's start at durations h0: the spline of h0 fills the knots, each part its own variables."""
        k = spline.solve(h0[None], self.W, self.problem.ends)
        M, q = k.M[0], k.q[0]
        v = self.v_fixed.copy()
        v[:, 1:-1] = k.velocity_bounds()[0][0][:, 1:]          # the left-end velocity of every interval
        x = np.zeros(self.nx)
        x[self.ih] = h0
        inside = self.iM >= 0
        x[self.iM[inside]], x[self.iv[inside]] = M[inside], v[inside]
        x[self.iq[:, [1, self.n - 1]]] = q[:, [1, self.n - 1]]
        for part in self.parts:
            part.start(self, k, x)
        return x

    def violation(self, x: np.ndarray, g: np.ndarray) -> float:
        """The NLP's max violation of rows and bounds at (x, g)."""
        return max(float(np.max(np.maximum(self.lbg - g, g - self.ubg), initial=0.0)),
                   float(np.max(np.maximum(self.lbx - x, x - self.ubx), initial=0.0)))
