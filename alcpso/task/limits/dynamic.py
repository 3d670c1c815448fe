"""The families that need the arm's dynamics: joint torque limits, torque-rate limits and the energy term.

Torque is not piecewise polynomial (it is RNEA of the spline's q, q̇, q̈), so it is sampled: at
``torques.points(n)`` points per interval for the smooth rows and the NLP rows (which screen at fewer
first), each held to ``MARGIN`` times its limit; the check of ``evaluate`` bounds the torque between the
samples and samples again, denser and then at 1 kHz, every interval whose samples cannot vouch for it
(``torques.peaks``). The torque rate dτ/dt = J_τ(y) ẏ (y = q, q̇, q̈) is sampled the same way, with both
ends of each interval (the jerk jumps at the knots); its rows' derivatives need those of J_τ, the second
derivatives of RNEA, which come from casadi (``_rate_jacobian``).
"""

from __future__ import annotations

import numpy as np

from . import Batch, Columns, Family, Part, unit_rows


class Torque(Family):
    """|τ_j(t)| <= T_j."""

    sampled = True

    def columns(self, problem) -> Columns:
        return Columns(tuple(f"torque[q{j + 1}]" for j in range(problem.joints)), "N m",
                       tuple(map(float, problem.limits.torque_nm)))

    def check(self, batch: Batch) -> np.ndarray:
        """The bound of ``torques.peaks`` on every interval, less the limit: where the samples alone cannot
        vouch for an interval it is sampled again (at last at 1 kHz), so that "feasible" holds at 1 kHz."""
        from ..torques import peaks

        p = batch.problem
        limit = np.asarray(p.limits.torque_nm, float)
        bound = peaks(p.dynamics, batch.knots, batch.H, batch.torques[0], p.waypoints[:, -1], limit)
        return bound.max(axis=1) - limit

    def smooth(self, b: Batch):
        from ..torques import MARGIN

        T = MARGIN * np.asarray(b.problem.limits.torque_nm)
        tau, _, dtau, _ = b.torques
        x = (tau / T).reshape(b.P, -1)
        dx = (dtau / T[:, None]).reshape(b.P, -1, b.n) if b.jacobian else None
        return unit_rows(x, dx)

    def sparse(self, nlp) -> Part:
        part, new = _sparse_part(nlp)
        part.add_rows(nlp)
        return part if new else Part()


class Energy(Family):
    """k_e times the integral of the summed squared torques (N² m² s), a term of the objective."""

    part = "energy"

    def part_value(self, batch: Batch) -> np.ndarray:
        return batch.torques[1]

    def objective(self, batch: Batch) -> np.ndarray:
        return batch.problem.k_e * batch.torques[1]

    def smooth_objective(self, b: Batch):
        _, energy, _, denergy = b.torques
        k_e = b.problem.k_e
        return k_e * energy, (k_e * denergy if b.jacobian else None)

    def sparse(self, nlp) -> Part:
        part, new = _sparse_part(nlp)
        part.k_e = nlp.problem.k_e
        return part if new else Part()


class TorqueRate(Family):
    """|dτ_j/dt| <= R_j (N m/s): how fast a drive can change its torque (Franka states 1000 N m/s)."""

    sampled = True

    def columns(self, problem) -> Columns:
        return Columns(tuple(f"torque_rate[q{j + 1}]" for j in range(problem.joints)), "N m/s",
                       tuple(map(float, problem.limits.torque_rate_nm_s)))

    def check(self, batch: Batch) -> np.ndarray:
        """The bound of ``torques.rate_peaks`` on every interval, less the limit, as the torque's check."""
        from ..torques import rate_peaks

        p = batch.problem
        limit = np.asarray(p.limits.torque_rate_nm_s, float)
        return rate_peaks(p.dynamics, batch.knots, batch.H, batch.torque_rates, limit).max(axis=1) - limit

    def smooth(self, b: Batch):
        from ..torques import MARGIN

        R = MARGIN * np.asarray(b.problem.limits.torque_rate_nm_s)
        if not b.jacobian:
            return unit_rows((b.torque_rates / R).reshape(b.P, -1), None)
        rate, drate = _rate_tangents(b)
        return unit_rows((rate / R).reshape(b.P, -1), (drate / R[:, None]).reshape(b.P, -1, b.n))

    def sparse(self, nlp) -> Part:
        part, new = _sparse_part(nlp)
        part.add_rate_rows(nlp)
        return part if new else Part()


def _rate_tangents(b: Batch):
    """dτ/dt at the samples of ``torques.rates`` (P, n, S + 1, N) and its derivatives in h (..., n)."""
    from .. import torques

    n, N = b.n, b.problem.joints
    S = torques.points(n)
    u = np.arange(S + 1) / S
    q, M = b.knots.q, b.knots.M
    rows = torques._rows
    y = [rows(x) for x in torques._spline_samples(q, M, b.H, u)]                       # (P, n, K, N)
    dy = [rows(x) for x in torques._spline_tangents(q, M, b.dq, b.dMd, b.H, u)]         # (P, n, K, N, n)
    dM, ddM = b.pieces[4], b.dpieces[2]
    jerk = np.broadcast_to(rows((dM / b.h)[..., None]), y[0].shape)
    djerk = ddM / b.h[..., None] - (dM / (b.h * b.h))[..., None] * b.unit                # (P, N, n, n)
    djerk = np.broadcast_to(np.moveaxis(djerk, 1, 2)[:, :, None], dy[0].shape)
    Y = np.concatenate(y, axis=-1).reshape(-1, 3 * N)
    Yd = np.concatenate([y[1], y[2], jerk], axis=-1).reshape(-1, 3 * N)
    rate, Fy, J = rate_terms(b.problem.dynamics, Y, Yd)
    dY = np.concatenate(dy, axis=-2).reshape(-1, 3 * N, n)
    dYd = np.concatenate([dy[1], dy[2], djerk], axis=-2).reshape(-1, 3 * N, n)
    drate = Fy @ dY + J @ dYd
    shape = y[0].shape
    return rate.reshape(shape), drate.reshape(shape + (n,))


def rate_terms(dynamics, Y: np.ndarray, Yd: np.ndarray):
    """dτ/dt (m, N), its derivative in y (m, N, 3N) and ∂τ/∂y (m, N, 3N) at m samples y = Y (m, 3N) with
    rates ẏ = Yd (q̇, q̈, q⃛), from the compiled casadi function mapped over m (one map per m, kept)."""
    m, N = Y.shape[0], dynamics.joints
    maps = dynamics.__dict__.setdefault("_rate_maps", {})
    if m not in maps:
        if len(maps) >= 16:
            maps.clear()
        maps[m] = _rate_jacobian(dynamics).map(m).buffer()
    buffer, evaluate = maps[m]
    Y, Yd = np.ascontiguousarray(Y, float), np.ascontiguousarray(Yd, float)
    rate, Fy, J = np.empty((m, N)), np.empty((m, 3 * N, N)), np.empty((m, 3 * N, N))
    # casadi's buffers are column-major: (3N, m) in is Y (m, 3N); each sample's (N, 3N) out is its transpose.
    buffer.set_arg(0, memoryview(Y))
    buffer.set_arg(1, memoryview(Yd))
    for k, out in enumerate((rate, Fy, J)):
        buffer.set_res(k, memoryview(out))
    evaluate()
    return rate, Fy.transpose(0, 2, 1), J.transpose(0, 2, 1)


def _rate_jacobian(dynamics):
    """(y, ẏ) -> (J_τ(y) ẏ, its Jacobian in y, J_τ(y)) as one casadi Function, compiled; one per dynamics."""
    import casadi as ca

    from ...base.codegen import compiled

    cached = getattr(dynamics, "_rate_jacobian", None)
    if cached is None:
        N = dynamics.joints
        y, yd = ca.SX.sym("y", 3 * N), ca.SX.sym("yd", 3 * N)
        J = ca.jacobian(dynamics.symbolic()(y), y)
        rate = ca.mtimes(J, yd)
        cached = compiled(ca.Function("alcpso_rate_jacobian", [y, yd],
                                      [rate, ca.densify(ca.jacobian(rate, y)), ca.densify(J)]))
        dynamics._rate_jacobian = cached
    return cached


def _torque_jacobian(dynamics):
    """tau(y) and dtau/dy as one casadi Function of y = (q, q̇, q̈), compiled; one per dynamics object."""
    import casadi as ca

    from ...base.codegen import compiled

    cached = getattr(dynamics, "_torque_jacobian", None)
    if cached is None:
        y = ca.SX.sym("y", 3 * dynamics.joints)
        tau = dynamics.symbolic()(y)
        cached = compiled(ca.Function("alcpso_torque_jacobian", [y], [tau, ca.densify(ca.jacobian(tau, y))]))
        dynamics._torque_jacobian = cached
    return cached


def _sparse_part(nlp):
    """The one NLP part that samples the torques for both dynamic families, and whether it is new."""
    part = nlp.shared.get("dynamics")
    if part is None:
        part = nlp.shared["dynamics"] = DynamicsPart(nlp)
        return part, True
    return part, False


class DynamicsPart(Part):
    """Torques at u = k / S (k = 0 .. S) of every interval of the NLP, from the interval's own variables.

    With s = u h, an interval's joint values are q0 + s v0 + s^2 M0 / 2 + s^3 (M1 - M0) / (6 h), their
    rate and acceleration: polynomials in the interval's local variables z = (h, q0, v0, M0, M1), 1 + 4N of
    them (the fixed ones, index -1, drop out). The torque's derivatives in y = (q, q̇, q̈) come from casadi
    (RNEA written out, ``ArmDynamics.symbolic``), mapped over every sample in one call; the chain rule to z
    is numpy. The torque rows are the samples k < S held to MARGIN T (as the SLSQP rows); the energy is the
    trapezoid rule over all S + 1 points of each interval (k = S is the next interval's first point, equal
    to it where the spline rows hold, so that no interval's energy touches its neighbour's variables).

    S is ``nlp.torque_samples``: ``torques.points(n)``, as the smooth rows, doubled by the large-scale path
    while the check of ``evaluate`` finds the answer outside between the samples.

    The Hessian is exact in the spline's own curvature (y in z) and Gauss-Newton in tau: the multipliers'
    lam' d2tau/dy2 (and the energy's tau' d2tau/dy2) are left out. With them (casadi's SX Hessian of RNEA,
    27 495 instructions a sample) IPOPT took 27 iterations on ur5_torque at K_T = 1 instead of 29, and the
    same 10 and 9 at K_T = 0.5 and 0, for six times the time per iteration.

    The torque-rate rows (``add_rate_rows``) hold dτ/dt = J_τ(y) ẏ at all S + 1 samples of each interval
    (its own end too: the jerk jumps at the knots), from the compiled function of (y, ẏ); likewise their
    Hessian carries the curvature of y and of ẏ = (q̇, q̈, q⃛) in z, without the rate's own in (y, ẏ).
    """

    def __init__(self, nlp):
        N, n = nlp.N, nlp.n
        S = nlp.torque_samples
        self.S, self.u = S, np.arange(S + 1) / S
        self.rows, self.rate_rows, self.k_e = None, None, 0.0
        self.first = _torque_jacobian(nlp.problem.dynamics).map(n * (S + 1)).buffer()
        # Local variables of each interval: h, then q0, v0, M0, M1 of every joint.
        self.L = np.concatenate([nlp.ih[:, None], nlp.iq[:, :-1].T, nlp.iv[:, :-1].T, nlp.iM[:, :-1].T,
                                 nlp.iM[:, 1:].T], axis=1)                        # (n, 1 + 4N)
        self.upper = np.triu_indices(1 + 4 * N)
        self.dynamics = nlp.problem.dynamics
        self._at = self._rate_at = None

    def add_rows(self, nlp) -> None:
        from ..torques import MARGIN

        T = np.asarray(nlp.problem.limits.torque_nm, float)
        self.T = T
        bound = MARGIN * nlp.shrink
        self.rows = nlp.rows((nlp.n, self.S, nlp.N), (0, 1, 2), -bound, bound)

    def add_rate_rows(self, nlp) -> None:
        """The torque-rate rows: every sample k = 0 .. S of each interval (its own end too, where the
        jerk jumps), held to MARGIN R."""
        from ..torques import MARGIN

        self.R = np.asarray(nlp.problem.limits.torque_rate_nm_s, float)
        bound = MARGIN * nlp.shrink
        self.rate_rows = nlp.rows((nlp.n, self.S + 1, nlp.N), (0, 1, 2), -bound, bound)

    def _rates(self, s):
        """dτ/dt (n, K, N), its Jacobian in z (n, K, N, nz), and its derivatives in y and ẏ (n, K, N, 3N)."""
        if self._rate_at is not None and np.array_equal(self._rate_at[0], s.x):
            return self._rate_at[1]
        Y, Jy = self._samples(s)[:2]
        n, K, N3, nz = Jy.shape
        N = N3 // 3
        h = s.h[:, None]
        d = (s.M[:, 1:] - s.M[:, :-1]).T                                  # (n, N)
        jerk = np.broadcast_to((d / h)[:, None, :], (n, K, N))
        Yd = np.concatenate([Y.reshape(n, K, N3)[..., N:], jerk], axis=-1).reshape(n * K, N3)
        Jj = np.zeros((n, N, nz))                                          # d jerk / dz
        j = np.arange(N)
        Jj[:, :, 0] = -d / (h * h)
        Jj[:, j, 1 + 2 * N + j] = -1.0 / h
        Jj[:, j, 1 + 3 * N + j] = 1.0 / h
        Jyd = np.concatenate([Jy[:, :, N:], np.broadcast_to(Jj[:, None], (n, K, N, nz))], axis=2)
        rate, Fy, J = (x.reshape((n, K) + x.shape[1:]) for x in rate_terms(self.dynamics, Y, Yd))
        out = (rate, Fy @ Jy + J @ Jyd, Fy, J)
        self._rate_at = (s.x.copy(), out)
        return out

    def _samples(self, s):
        """y (n, K, 3N), its Jacobian in z (n, K, 3N, nz), tau (n, K, N), dtau/dy and dtau/dz, cached per x."""
        if self._at is not None and np.array_equal(self._at[0], s.x):
            return self._at[1]
        N = s.M.shape[0]
        u = self.u[None, :, None]                                       # (1, K, 1)
        h = s.h[:, None, None]
        q0, v0, M0, M1 = (x.T[:, None, :] for x in (s.q[:, :-1], s.v[:, :-1], s.M[:, :-1], s.M[:, 1:]))
        d = M1 - M0
        pos = q0 + u * h * v0 + h * h * (u * u / 2 * M0 + u ** 3 / 6 * d)
        vel = v0 + u * h * M0 + u * u * h * d / 2
        acc = M0 + u * d
        n, K = pos.shape[:2]
        nz = 1 + 4 * N
        Jy = np.zeros((n, K, 3, N, nz))                                  # d(pos, vel, acc) / dz
        Jy[:, :, 0, :, 0] = u * v0 + 2 * h * (u * u / 2 * M0 + u ** 3 / 6 * d)
        Jy[:, :, 1, :, 0] = u * M0 + u * u * d / 2
        j = np.arange(N)
        per_joint = {(0, 1): 1.0, (0, 2): u * h, (0, 3): h * h * (u * u / 2 - u ** 3 / 6), (0, 4): h * h * u ** 3 / 6,
                     (1, 2): 1.0, (1, 3): u * h - u * u * h / 2, (1, 4): u * u * h / 2,
                     (2, 3): 1.0 - u, (2, 4): u}                        # (y component, z block): value
        for (c, block), value in per_joint.items():
            Jy[:, :, c, j, 1 + (block - 1) * N + j] = value
        Jy = Jy.reshape(n, K, 3 * N, nz)
        Y = np.ascontiguousarray(np.concatenate([pos, vel, acc], axis=2).reshape(n * K, 3 * N))
        tau, Jt = np.empty((n, K, N)), np.empty((n, K, 3 * N, N))
        # casadi's buffers are column-major: (3N, m) in is Y (m, 3N); each sample's J (N, 3N) out is J'.
        buffer, evaluate = self.first
        buffer.set_arg(0, memoryview(Y))
        buffer.set_res(0, memoryview(tau))
        buffer.set_res(1, memoryview(Jt))
        evaluate()
        J = Jt.transpose(0, 1, 3, 2)
        out = (Y, Jy, tau, J, J @ Jy)
        self._at = (s.x.copy(), out)
        return out

    def _weights(self, s) -> np.ndarray:
        """(n, K) trapezoid weights of the energy at the samples, c_k h / S."""
        w = np.ones(self.S + 1)
        w[0] = w[-1] = 0.5
        return s.h[:, None] * w / self.S

    def constraints(self, nlp, s, out):
        if self.rows is not None:
            out[self.rows] = self._samples(s)[2][:, :-1] / self.T
        if self.rate_rows is not None:
            out[self.rate_rows] = self._rates(s)[0] / self.R

    def jacobian(self, nlp, s):
        terms = []
        if self.rows is not None:
            dz = self._samples(s)[4][:, :-1] / self.T[:, None]              # (n, S, N, nz)
            terms.append((self.rows[..., None], self.L[:, None, None, :], dz))
        if self.rate_rows is not None:
            dz = self._rates(s)[1] / self.R[:, None]                        # (n, S + 1, N, nz)
            terms.append((self.rate_rows[..., None], self.L[:, None, None, :], dz))
        return terms

    def objective(self, nlp, s) -> float:
        if not self.k_e:
            return 0.0
        tau = self._samples(s)[2]
        return float(self.k_e * (self._weights(s) * (tau * tau).sum(-1)).sum())

    def gradient(self, nlp, s, out):
        if not self.k_e:
            return
        _, _, tau, _, dz = self._samples(s)
        w = self._weights(s)
        de = 2.0 * np.einsum("ika,ikaz->ikz", tau, dz)                      # d|tau|^2 / dz
        g = self.k_e * (w[..., None] * de).sum(1)                           # (n, nz)
        g[:, 0] += self.k_e * (w / s.h[:, None] * (tau * tau).sum(-1)).sum(1)
        keep = self.L >= 0
        np.add.at(out, self.L[keep], g[keep])

    def hessian(self, nlp, s, sigma, lam):
        Y, Jy, tau, J, dz = self._samples(s)
        n, K, N = tau.shape
        lam_k = np.zeros((n, K, N))
        if self.rows is not None:
            lam_k[:, :-1] = lam[self.rows] / self.T
        w = self._weights(s)
        mu = sigma * self.k_e * w                                           # (n, K)
        # Gauss-Newton in tau: 2 mu dtau' dtau, without the curvature of tau itself (see the class).
        Jz = np.sqrt(2.0 * mu)[..., None, None] * dz                        # (n, K, N, nz)
        H = np.einsum("ikaz,ikaw->izw", Jz, Jz)                             # (n, nz, nz)
        # The curvature of y in z, weighted by dG/dy.
        gy = np.einsum("ika,ikac->ikc", lam_k + 2.0 * mu[..., None] * tau, J).reshape(n, K, 3, N)
        u = self.u[None, :, None]
        h = s.h[:, None, None]
        M0, d = s.M[:, :-1].T[:, None, :], (s.M[:, 1:] - s.M[:, :-1]).T[:, None, :]
        gp, gv = gy[:, :, 0], gy[:, :, 1]
        if self.rate_rows is not None:      # the rate's rows: the curvature of y and of ẏ = (q̇, q̈, q⃛) in z
            _, _, Fy, Jr = self._rates(s)
            lam_r = lam[self.rate_rows] / self.R
            wy = np.einsum("ika,ikac->ikc", lam_r, Fy).reshape(n, K, 3, N)
            wyd = np.einsum("ika,ikac->ikc", lam_r, Jr).reshape(n, K, 3, N)
            gp, gv = gp + wy[:, :, 0], gv + wy[:, :, 1] + wyd[:, :, 0]
            gj, hj, dj = wyd[:, :, 2].sum(1), s.h[:, None], (s.M[:, 1:] - s.M[:, :-1]).T    # jerk = d / h
            H[:, 0, 0] += (gj * 2.0 * dj / hj ** 3).sum(-1)
            for block, value in ((3, gj / (hj * hj)), (4, -gj / (hj * hj))):
                cols = 1 + (block - 1) * N + np.arange(N)
                H[:, 0, cols] += value
                H[:, cols, 0] += value
        H[:, 0, 0] += (gp * 2 * (u * u / 2 * M0 + u ** 3 / 6 * d)).sum((1, 2))
        cross = {2: gp * u, 3: gp * 2 * h * (u * u / 2 - u ** 3 / 6) + gv * (u - u * u / 2),
                 4: gp * 2 * h * u ** 3 / 6 + gv * u * u / 2}
        for block, values in cross.items():
            cols = 1 + (block - 1) * N + np.arange(N)
            H[:, 0, cols] += values.sum(1)
            H[:, cols, 0] += values.sum(1)
        if self.k_e:
            de = 2.0 * np.einsum("ika,ikaz->ikz", tau, dz)
            c = sigma * self.k_e * ((w / s.h[:, None])[..., None] * de).sum(1)   # (n, nz)
            H[:, 0, :] += c
            H[:, :, 0] += c
        r, c = self.upper
        return [(self.L[:, r], self.L[:, c], H[:, r, c])]
