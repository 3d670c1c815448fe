"""The kinematic families: velocity, acceleration and jerk per joint, and the total time.

For a cubic spline each bound is exact: the velocity is checked at the knots and at the interior
extremum of every interval, the acceleration (piecewise linear) at the knots, the jerk (constant per
interval) on every interval. The smooth rows unroll each maximum into its pieces, divided by the limit,
x = value / limit, as "1 - x^2 >= 0" (both signs in one row: SLSQP's work per iteration grows with the
rows). The velocity's vertex s* = clip(h M0 / (M0 - M1), 0, h) is C^1 in h (at an interior vertex
dv/ds = 0; clamped to an end it is that end's velocity).

The NLP rows (see ``solvers.largescale`` for the variables): acceleration as bounds on the knot
accelerations; jerk as J h -/+ (M_{i+1} - M_i) >= 0; the total time as running sums c_i = h_0 + ... + h_i
with c_{n-1} <= T_m (so that no row is dense); the velocity, exactly and everywhere, by one angle theta per
interior knot and joint, v = -V cos(2 theta), whose cosine and sine give the roots of both margins,
a+ = sqrt(1 - v / V) = sqrt(2) cos(theta) and a- = sqrt(1 + v / V) = sqrt(2) sin(theta). Inside an interval
the margin V -/+ v(t) is a quadratic with Bernstein coefficients (a0^2, a0^2 -/+ M_i h / (2 V), a1^2) (in
units of V); a quadratic with Bernstein coefficients (p, r, s) is >= 0 on its interval if and only if
p, s >= 0 and r + sqrt(p s) >= 0, here a0^2 -/+ M_i h / (2 V) + a0 a1 >= 0. No samples, no cuts. One angle
instead of two roots with a row each took 25 to 30 % off an IPOPT iteration at 400 x 6 (docs/solvers.md).
"""

from __future__ import annotations

import numpy as np

from ...schema import MIN_H
from . import Batch, Columns, Family, Part, unit_rows

FLOOR = 0.1                 # the least velocity margin a start gets (see VelocityPart.start)
SIDES = (1.0, -1.0)         # the upper (v <= V) and the lower (v >= -V) limit


def _per_joint(kind: str, problem, unit: str, limits) -> Columns:
    return Columns(tuple(f"{kind}[q{j + 1}]" for j in range(problem.joints)), unit, tuple(map(float, limits)))


def _limit(values, shape=(None, slice(None), None)) -> np.ndarray:
    return np.asarray(values, float)[shape]


class Velocity(Family):
    """|q̇_j(t)| <= V_j at every instant."""

    def columns(self, problem) -> Columns:
        return _per_joint("velocity", problem, "deg/s", problem.limits.velocity_deg_s)

    def check(self, batch: Batch) -> np.ndarray:
        return batch.extrema[0] - batch.problem.limits.velocity_deg_s

    def smooth(self, b: Batch):
        P, n, h = b.P, b.n, b.h
        V = _limit(b.problem.limits.velocity_deg_s)
        _, _, M0, M1, dM, v0, s_raw, s = b.pieces
        v_star = v0 + M0 * s + dM * s * s / (2.0 * h)
        x = np.concatenate([(v0[..., 1:] / V).reshape(P, -1), (v_star / V).reshape(P, -1)], axis=1)
        if not b.jacobian:
            return unit_rows(x, None)
        dM0, _, ddM, dv0 = b.dpieces
        e, ss, hh = b.unit, s[..., None], h[..., None]
        dv_star = dv0 + dM0 * ss + ddM * (ss * ss / (2.0 * hh)) - (dM * s * s / (2.0 * h * h))[..., None] * e
        # At s* = h (the vertex beyond the interval) the point itself moves with h_i: + a(h) dh_i.
        at_end = (s_raw >= h) & (dM != 0.0)
        dv_star += np.where(at_end, M1, 0.0)[..., None] * e
        Vd = V[..., None]
        dx = np.concatenate([(dv0[..., 1:, :] / Vd).reshape(P, -1, n), (dv_star / Vd).reshape(P, -1, n)], axis=1)
        return unit_rows(x, dx)

    def sparse(self, nlp) -> Part:
        return VelocityPart(nlp)


def _roots(theta: np.ndarray, k: int):
    """The margin root of side k, sqrt(1 -/+ v / V), at the angles theta (v = -V cos 2 theta): its value and
    first and second derivatives in theta (sqrt 2 cos theta for the upper limit, sqrt 2 sin theta for the
    lower)."""
    c, s = np.sqrt(2) * np.cos(theta), np.sqrt(2) * np.sin(theta)
    return (c, -s, -c) if k == 0 else (s, c, -s)


class VelocityPart(Part):
    """The angles theta (fixed at both ends: pi/4 at rest, v = 0), v / V + cos 2 theta = 0 at the interior
    knots, and the two Bernstein margin rows of every interval."""

    def __init__(self, nlp):
        N, n = nlp.N, nlp.n
        self.V = _limit(nlp.problem.limits.velocity_deg_s, (slice(None), None)) * nlp.shrink
        self.ia = np.full((N, n + 1), -1)
        self.ia[:, 1:-1] = nlp.variables((n - 1, N), (1, 0), 0.0, np.pi / 2)
        # the ends' angles, fixed: pi/4 at rest (v = 0), else v = -V cos 2 theta of the given end velocity
        self.fixed = 0.5 * np.arccos(np.clip(-nlp.v_fixed / self.V, -1.0, 1.0))
        self.r_root = nlp.rows((n - 1, N), (1, 0), 0.0, 0.0)
        self.r_peak = nlp.rows((2, n, N), (0, 2, 1), 0.0, np.inf)

    def theta(self, s) -> np.ndarray:
        return np.where(self.ia >= 0, s.x[self.ia], self.fixed)

    def start(self, nlp, knots, x):
        # Each angle starts where both margins are >= FLOOR (a root at its bound 0 has no slope: IPOPT then
        # crawled, 205 iterations instead of 33 on the random 6-joint task at 200 intervals from 0.6 T_m).
        v = np.zeros((nlp.N, nlp.n + 1))
        v[:, 1:-1] = knots.velocity_bounds()[0][0][:, 1:]        # the left-end velocity of every interval
        inside = self.ia >= 0
        x[self.ia[inside]] = 0.5 * np.arccos(-np.clip(v / self.V, FLOOR - 1, 1 - FLOOR))[inside]

    def constraints(self, nlp, s, out):
        a = self.theta(s)
        out[self.r_root] = s.v[:, 1:-1] / self.V + np.cos(2 * a[:, 1:-1])
        M0 = s.M[:, :-1]
        for k, side in enumerate(SIDES):
            r = _roots(a, k)[0]
            a0, a1 = r[:, :-1], r[:, 1:]
            out[self.r_peak[k]] = a0 * a0 - side * M0 * s.h / (2 * self.V) + a0 * a1

    def jacobian(self, nlp, s):
        a, ia = self.theta(s), self.ia
        iM0, ih = nlp.iM[:, :-1], nlp.ih_grid
        terms = [(self.r_root, nlp.iv[:, 1:-1], 1.0 / self.V), (self.r_root, ia[:, 1:-1], -2 * np.sin(2 * a[:, 1:-1]))]
        for k, side in enumerate(SIDES):
            r, dr, _ = _roots(a, k)
            a0, a1 = r[:, :-1], r[:, 1:]
            terms += [(self.r_peak[k], ia[:, :-1], (2 * a0 + a1) * dr[:, :-1]),
                      (self.r_peak[k], ia[:, 1:], a0 * dr[:, 1:]),
                      (self.r_peak[k], iM0, -side * s.h / (2 * self.V)),
                      (self.r_peak[k], ih, -side * s.M[:, :-1] / (2 * self.V))]
        return terms

    def hessian(self, nlp, s, sigma, lam):
        a, ia = self.theta(s), self.ia
        terms = [(ia[:, 1:-1], ia[:, 1:-1], -4 * np.cos(2 * a[:, 1:-1]) * lam[self.r_root])]
        for k, side in enumerate(SIDES):
            lk = lam[self.r_peak[k]]
            r, dr, ddr = _roots(a, k)
            a0, a1, d0, d1 = r[:, :-1], r[:, 1:], dr[:, :-1], dr[:, 1:]
            # a0^2 + a0 a1 (+ terms linear in M0 h) as a function of the angles at both ends
            terms += [(ia[:, :-1], ia[:, :-1], lk * (2 * d0 * d0 + (2 * a0 + a1) * ddr[:, :-1])),
                      (ia[:, :-1], ia[:, 1:], lk * d0 * d1), (ia[:, 1:], ia[:, 1:], lk * a0 * ddr[:, 1:]),
                      (nlp.iM[:, :-1], nlp.ih_grid, -side * lk / (2 * self.V))]
        return terms


class Acceleration(Family):
    """|q̈_j(t)| <= A_j: the acceleration is piecewise linear, so its knots."""

    def columns(self, problem) -> Columns:
        return _per_joint("acceleration", problem, "deg/s^2", problem.limits.acceleration_deg_s2)

    def check(self, batch: Batch) -> np.ndarray:
        return batch.extrema[1] - batch.problem.limits.acceleration_deg_s2

    def smooth(self, b: Batch):
        A = _limit(b.problem.limits.acceleration_deg_s2)
        x = (b.knots.M[..., 1:-1] / A).reshape(b.P, -1)
        dx = (b.dMd[..., 1:-1, :] / A[..., None]).reshape(b.P, -1, b.n) if b.jacobian else None
        return unit_rows(x, dx)

    def sparse(self, nlp) -> Part:
        A = np.broadcast_to(_limit(nlp.problem.limits.acceleration_deg_s2, (slice(None), None)) * nlp.shrink,
                            nlp.iM.shape)
        inside = nlp.iM >= 0
        nlp.bound(nlp.iM[inside], -A[inside], A[inside])
        return Part()


class Jerk(Family):
    """|q⃛_j| <= J_j: constant on each interval."""

    def columns(self, problem) -> Columns:
        return _per_joint("jerk", problem, "deg/s^3", problem.limits.jerk_deg_s3)

    def check(self, batch: Batch) -> np.ndarray:
        return batch.extrema[2] - batch.problem.limits.jerk_deg_s3

    def smooth(self, b: Batch):
        J, h = _limit(b.problem.limits.jerk_deg_s3), b.h
        dM = b.pieces[4]
        x = (dM / h / J).reshape(b.P, -1)
        if not b.jacobian:
            return unit_rows(x, None)
        djerk = b.dpieces[2] / h[..., None] - (dM / (h * h))[..., None] * b.unit
        return unit_rows(x, (djerk / J[..., None]).reshape(b.P, -1, b.n))

    def sparse(self, nlp) -> Part:
        return JerkPart(nlp)


class JerkPart(Part):
    """J h -/+ (M_{i+1} - M_i) >= 0 on every interval and joint."""

    def __init__(self, nlp):
        self.J = _limit(nlp.problem.limits.jerk_deg_s3, (slice(None), None)) * nlp.shrink
        self.rows = nlp.rows((2, nlp.n, nlp.N), (0, 2, 1), 0.0, np.inf)

    def constraints(self, nlp, s, out):
        d = s.M[:, 1:] - s.M[:, :-1]
        for k, side in enumerate(SIDES):
            out[self.rows[k]] = self.J * s.h - side * d

    def jacobian(self, nlp, s):
        terms = []
        for k, side in enumerate(SIDES):
            terms += [(self.rows[k], nlp.ih_grid, self.J), (self.rows[k], nlp.iM[:, 1:], -side),
                      (self.rows[k], nlp.iM[:, :-1], side)]
        return terms


class TotalTime(Family):
    """sum(h) <= T_m."""

    def columns(self, problem) -> Columns:
        return Columns(("total_time",), "s", (float(problem.limits.total_time_s),))

    def check(self, batch: Batch) -> np.ndarray:
        return (batch.total - batch.problem.limits.total_time_s)[:, None]

    def smooth(self, b: Batch):
        T = b.problem.limits.total_time_s
        c = (1.0 - b.total / T)[:, None]
        return c, (np.full((b.P, 1, b.n), -1.0 / T) if b.jacobian else None)

    def sparse(self, nlp) -> Part:
        return TotalTimePart(nlp)


class TotalTimePart(Part):
    """Running sums c_i = c_{i-1} + h_i, 0 <= c <= T_m: the bound on c_{n-1} is the limit."""

    def __init__(self, nlp):
        T = nlp.problem.limits.total_time_s
        nlp.bound(nlp.ih, MIN_H, T)
        self.ic = nlp.variables((nlp.n,), (0,), 0.0, T)
        self.rows = nlp.rows((nlp.n,), (0,), 0.0, 0.0)

    def start(self, nlp, knots, x):
        x[self.ic] = np.cumsum(x[nlp.ih])

    def constraints(self, nlp, s, out):
        c = s.x[self.ic]
        out[self.rows] = c - np.concatenate([[0.0], c[:-1]]) - s.h

    def jacobian(self, nlp, s):
        return [(self.rows, self.ic, 1.0), (self.rows[1:], self.ic[:-1], -1.0), (self.rows, nlp.ih, -1.0)]
