"""The joint ranges: lower_j <= q_j(t) <= upper_j at every instant, for the joints that have a range.

On each interval the position is a cubic, q(s) = q0 + v0 s + M0 s^2 / 2 + dM s^3 / (6 h), so its extremes lie
at the knots or where the velocity v(s) = v0 + M0 s + dM s^2 / (2 h) vanishes. The exact check takes both
roots of v on every interval (clipped into [0, h]); where v has no real root it takes the vertex of v
instead, which moves continuously into the double root, so the smooth rows (q at the two virtual knots and
at both candidates, each a point of the curve) have no jump. The NLP rows are the Bernstein coefficients of
each interval's cubic after one subdivision at its middle: the curve lies in their hull, so the rows are
sufficient; the check that judges the answer is the exact one above.

Rows only where a range can be reached: a trajectory within the velocity and acceleration limits passes
beyond the span of its plan points by at most V^2 / (2 A) (it crosses the span's edge at most at V and
turns back at most at A), so a joint whose span so widened lies inside its range gets no rows (its check
stays): the UR5's +-360 deg ranges cost the solvers nothing.
"""

from __future__ import annotations

import math

import numpy as np

from . import Batch, Columns, Family, Part

# The NLP's rows per interval: r = alpha q0 + (1 - alpha) q1 + h (beta0 v0 + beta1 v1), the inner Bernstein
# coefficients of the two halves of the interval's cubic (b0 = q0, b1 = q0 + v0 h / 3, b2 = q1 - v1 h / 3,
# b3 = q1 split by de Casteljau at 1/2).
BERNSTEIN = np.array([[1.0, 1 / 6, 0.0], [0.75, 1 / 6, -1 / 12], [0.5, 1 / 8, -1 / 8], [0.25, 1 / 12, -1 / 6],
                      [0.0, 0.0, -1 / 6]])


class Position(Family):
    """q_j(t) within [lower_j, upper_j], for every joint whose range bounds a side."""

    sparse_exact = False

    def __init__(self, problem):
        self.joints = np.array(problem.limits.bounded_joints, dtype=int)
        pairs = np.array(problem.limits.position_deg, float)[self.joints]          # (B, 2), a side may be inf
        self.lower, self.upper = pairs[:, 0], pairs[:, 1]
        # The smooth rows need two finite sides: an open side goes as far beyond the plan points as the
        # bound side is from them, twice over (no plan point or overshoot comes near it).
        W = problem.waypoints[self.joints]
        span = 2.0 * (np.abs(W - np.where(np.isfinite(pairs[:, :1]), pairs[:, :1], pairs[:, 1:])).max(axis=1) + 360.0)
        lo = np.where(np.isfinite(self.lower), self.lower, self.upper - span)
        hi = np.where(np.isfinite(self.upper), self.upper, self.lower + span)
        self.mid, self.half = (lo + hi) / 2, (hi - lo) / 2
        lim = problem.limits
        V, A = (np.asarray(x, float)[self.joints] for x in (lim.velocity_deg_s, lim.acceleration_deg_s2))
        reach = V * V / (2 * A)
        self.rowed = np.flatnonzero((W.min(axis=1) - reach <= self.lower) | (W.max(axis=1) + reach >= self.upper))

    def columns(self, problem) -> Columns:
        scale = [float(h) if math.isfinite(lo) and math.isfinite(hi) else 180.0
                 for lo, hi, h in zip(self.lower, self.upper, self.half)]
        return Columns(tuple(f"position[q{j + 1}]" for j in self.joints), "deg", tuple(scale))

    def candidates(self, b: Batch, J: np.ndarray, jacobian: bool = False):
        """q at both critical points of every interval (P, len(J), 2, n) of the joints J, and its derivative
        along h."""
        q, _, M0, _, dM, v0, *_ = b.pieces
        h = b.h
        M0, dM, v0, q0 = M0[:, J], dM[:, J], v0[:, J], q[:, J, :-1]
        s, kind = critical(h, M0, dM, v0)                                    # (P, B, 2, n)
        h2, M0_, dM_, v0_, q0_ = h[:, :, None], M0[:, :, None], dM[:, :, None], v0[:, :, None], q0[:, :, None]
        value = q0_ + s * (v0_ + s * (M0_ / 2 + s * dM_ / (6 * h2)))
        if not jacobian:
            return value, None
        dM0, _, ddM, dv0 = (d[:, J, None] for d in b.dpieces)                  # (P, B, 1, n, n)
        dq0 = b.dq[:, J, None, :-1]
        e, ss, hh = b.unit[:, :, None], s[..., None], h2[..., None]
        dvalue = (dq0 + dv0 * ss + dM0 * (ss * ss / 2) + ddM * (ss ** 3 / (6 * hh))
                  - (dM_ * s ** 3 / (6 * h2 * h2))[..., None] * e)
        # Where s is not a root of v, q(s) moves with s too: v(s) ds/dh (s = h moves with h_i; the vertex
        # s = -M0 h / dM with M0, dM and h).
        v_s = v0_ + M0_ * s + dM_ * s * s / (2 * h2)
        with np.errstate(divide="ignore", invalid="ignore"):
            ds_vertex = np.where(kind[..., None] == VERTEX,
                                 -(dM0 * hh + M0_[..., None] * e) / dM_[..., None]
                                 + (M0_ * h2 / (dM_ * dM_))[..., None] * ddM, 0.0)
        ds = np.where(kind[..., None] == AT_END, e, ds_vertex)
        return value, dvalue + v_s[..., None] * ds

    def check(self, b: Batch) -> np.ndarray:
        knots = b.knots.q[:, self.joints]                                     # (P, B, knots)
        inside = self.candidates(b, self.joints)[0].reshape(b.P, self.joints.size, -1)
        top = np.maximum(knots.max(axis=2), inside.max(axis=2))
        bottom = np.minimum(knots.min(axis=2), inside.min(axis=2))
        return np.maximum(top - self.upper, self.lower - bottom)

    def smooth(self, b: Batch):
        if not self.rowed.size:
            return None
        n, J = b.n, self.joints[self.rowed]
        half, mid = self.half[None, self.rowed, None], self.mid[None, self.rowed, None]
        virtual = b.knots.q[:, J][..., [1, n - 1]]                           # (P, R, 2)
        value, dvalue = self.candidates(b, J, b.jacobian)
        x = np.concatenate([((virtual - mid) / half).reshape(b.P, -1),
                            ((value - mid[..., None]) / half[..., None]).reshape(b.P, -1)], axis=1)
        c = 1.0 - x * x
        if not b.jacobian:
            return c, None
        dx = np.concatenate([(b.dq[:, J][:, :, [1, n - 1]] / half[..., None]).reshape(b.P, -1, n),
                             (dvalue / half[..., None, None]).reshape(b.P, -1, n)], axis=1)
        return c, -2.0 * x[..., None] * dx

    def sparse(self, nlp) -> Part:
        return PositionPart(nlp, self) if self.rowed.size else Part()


ROOT, VERTEX, AT_END, AT_START = 0, 1, 2, 3


def critical(h, M0, dM, v0):
    """Both roots s of v(s) = v0 + M0 s + dM s^2 / (2 h) per interval, clipped into [0, h] (P, B, 2, n), or
    the vertex of v twice where v has no real root; and what each is (ROOT, VERTEX, AT_END, AT_START)."""
    a, b, c = dM / (2 * h), M0, v0
    disc = b * b - 4 * a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        qd = -(b + np.copysign(np.sqrt(np.maximum(disc, 0.0)), b)) / 2       # the stable form of the roots
        quadratic = a != 0
        r1 = np.where(quadratic, qd / a, -c / b)
        r2 = np.where(quadratic, np.where(qd != 0, c / qd, r1), r1)
        vertex = -b / (2 * a)
        real = ~quadratic | (disc >= 0)
        r = np.stack([np.where(real, r1, vertex), np.where(real, r2, vertex)], axis=2)
    r = np.where(np.isfinite(r), r, 0.0)
    H = np.broadcast_to(h[:, :, None], r.shape)
    kind = np.where(real, ROOT, VERTEX)[:, :, None].repeat(2, axis=2)
    kind = np.where(r >= H, AT_END, np.where(r <= 0, AT_START, kind))
    return np.clip(r, 0.0, H), kind


class PositionPart(Part):
    """The virtual knots' positions bounded, and five Bernstein rows per interval and bounded joint."""

    def __init__(self, nlp, family: Position):
        self.J = family.joints[family.rowed]
        lower, upper = family.lower[family.rowed], family.upper[family.rowed]
        margin = (1.0 - nlp.shrink) * np.where(np.isfinite(lower) & np.isfinite(upper), upper - lower, 360.0)
        lo, hi = (lower + margin)[:, None], (upper - margin)[:, None]
        n, B = nlp.n, self.J.size
        virtual = nlp.iq[self.J][:, [1, n - 1]]
        nlp.bound(virtual, np.broadcast_to(lo, virtual.shape), np.broadcast_to(hi, virtual.shape))
        self.rows = nlp.rows((5, n, B), (0, 2, 1), np.broadcast_to(lo, (5, B, n)), np.broadcast_to(hi, (5, B, n)))
        self.alpha, self.beta0, self.beta1 = (BERNSTEIN[:, k, None, None] for k in range(3))

    def constraints(self, nlp, s, out):
        q, v, h = s.q[self.J], s.v[self.J], s.h
        out[self.rows] = (self.alpha * q[:, :-1] + (1 - self.alpha) * q[:, 1:]
                          + h * (self.beta0 * v[:, :-1] + self.beta1 * v[:, 1:]))

    def jacobian(self, nlp, s):
        iq, iv, v, J = nlp.iq[self.J], nlp.iv[self.J], s.v[self.J], self.J
        return [(self.rows, iq[:, :-1], self.alpha), (self.rows, iq[:, 1:], 1 - self.alpha),
                (self.rows, iv[:, :-1], self.beta0 * s.h), (self.rows, iv[:, 1:], self.beta1 * s.h),
                (self.rows, nlp.ih_grid[J], self.beta0 * v[:, :-1] + self.beta1 * v[:, 1:])]

    def hessian(self, nlp, s, sigma, lam):
        iv, ih, lk = nlp.iv[self.J], nlp.ih_grid[self.J], lam[self.rows]
        return [(iv[:, :-1], ih, (self.beta0 * lk).sum(axis=0)), (iv[:, 1:], ih, (self.beta1 * lk).sum(axis=0))]
