"""The torque family of the time-jerk problem: joint torques sampled on every interval of the spline,
their peaks, the energy integral of their squares, and exact derivatives of all of them in h.

Torque is not piecewise polynomial (it is RNEA of the spline's q, q̇, q̈), so its bound is checked at
``POINTS`` points per interval (s = h k / POINTS, k = 0 .. POINTS - 1; the next interval's first point
is this one's end, and the spline is C² there), each bound tightened by ``MARGIN``: a 1 kHz sampling of
the solved trajectory then stays within the limit (tests/test_torque_limits.py checks it densely).
"""

from __future__ import annotations

import numpy as np

POINTS = 8          # torque samples per interval
MARGIN = 0.995      # each sample is held to MARGIN times its limit


def _spline_samples(q, M, H, u):
    """q, q̇, q̈ (P, N, n, S) at s = u h of each interval, from knot positions q and accelerations M."""
    h = H[:, None, :, None]
    q0, q1 = q[..., :-1, None], q[..., 1:, None]
    M0, M1 = M[..., :-1, None], M[..., 1:, None]
    dM = M1 - M0
    v0 = (q1 - q0) / h - h * (2.0 * M0 + M1) / 6.0
    pos = q0 + u * h * v0 + h * h * (u * u / 2.0 * M0 + u ** 3 / 6.0 * dM)
    vel = v0 + u * h * M0 + u * u * h * dM / 2.0
    acc = M0 + u * dM
    return pos, vel, acc


def _spline_tangents(q, M, dq, dM_, H, u):
    """Derivatives of ``_spline_samples`` along the n unit directions of h: (P, N, n, S, n) each.

    The sample point moves with its interval (s = u h_i), so its own h_i enters through u as well."""
    n = H.shape[1]
    h = H[:, None, :, None]                          # (P, 1, n, 1)
    hh = h[..., None]
    uu = u[:, None]                                  # (S, 1)
    e = np.eye(n)[:, None, :]                        # (n intervals, 1, n directions)
    q0, q1 = q[..., :-1, None], q[..., 1:, None]
    M0, M1 = M[..., :-1, None], M[..., 1:, None]
    dM = M1 - M0
    v0 = (q1 - q0) / h - h * (2.0 * M0 + M1) / 6.0
    dq0, dq1 = dq[..., :-1, None, :], dq[..., 1:, None, :]
    dM0, dM1 = dM_[..., :-1, None, :], dM_[..., 1:, None, :]
    ddM = dM1 - dM0
    dv0 = ((dq1 - dq0) / hh - ((q1 - q0) / (h * h))[..., None] * e - ((2.0 * M0 + M1) / 6.0)[..., None] * e
           - hh * (2.0 * dM0 + dM1) / 6.0)
    dpos = (dq0 + uu * e * v0[..., None] + uu * hh * dv0
            + 2.0 * hh * e * (u * u / 2.0 * M0 + u ** 3 / 6.0 * dM)[..., None]
            + hh * hh * (uu * uu / 2.0 * dM0 + uu ** 3 / 6.0 * ddM))
    dvel = dv0 + uu * e * M0[..., None] + uu * hh * dM0 + uu * uu * e * dM[..., None] / 2.0 + uu * uu * hh * ddM / 2.0
    dacc = dM0 + uu * ddM
    return dpos, dvel, dacc


def _rows(x):
    """(P, N, n, S[, D]) -> (P, n, S, N[, D]): one sample per row of joint values."""
    return np.moveaxis(x, 1, 3)


def sample(dynamics, knots, H, end_deg, tangents=None):
    """Torques at the sample points of every row of H, the energy integral, and their derivatives.

    Parameters
    ----------
    dynamics : alcpso.dynamics.ArmDynamics
    knots : alcpso.spline.Knots
        The splines of H.
    H : (P, n) array
    end_deg : (N,) array
        The last plan point, where the trajectory ends at rest (the energy's last point).
    tangents : (dq, dM), each (P, N, n + 1, n), optional
        The knots' derivatives along the unit directions of h (``spline.tangent``, transposed as in
        ``TimeJerkProblem.smooth``): with them, the derivatives in h are returned too.

    Returns
    -------
    tau : (P, n, S, N) N m
    energy : (P,) N² m² s, the trapezoid rule on the sample points
    dtau : (P, n, S, N, n) or None
    denergy : (P, n) or None
    """
    P, n = H.shape
    S = POINTS
    u = np.arange(S) / S
    q, M = knots.q, knots.M
    pos, vel, acc = (_rows(x) for x in _spline_samples(q, M, H, u))
    N = pos.shape[-1]
    flat = [x.reshape(-1, N) for x in (pos, vel, acc)]
    if tangents is not None:
        tau, Jq, Jv, Ja = dynamics.derivatives(*flat)
    else:
        tau = dynamics.torques(*flat)
    tau = tau.reshape(P, n, S, N)
    tail = dynamics.static(np.asarray(end_deg, float))                # the end, at rest: (N,)
    f = (tau * tau).sum(-1)                                           # (P, n, S)
    f_end = np.concatenate([f[:, 1:, 0], np.full((P, 1), float(tail @ tail))], axis=1)   # (P, n)
    w = np.ones(S)
    w[0] = 0.5
    per = (f * w).sum(-1) + 0.5 * f_end                               # (P, n)
    energy = (H / S * per).sum(-1)
    if tangents is None:
        return tau, energy, None, None
    dpos, dvel, dacc = (_rows(x) for x in _spline_tangents(q, M, tangents[0], tangents[1], H, u))
    J = [x.reshape(P, n, S, N, N) for x in (Jq, Jv, Ja)]
    dtau = sum(np.einsum("pisab,pisbk->pisak", Jx, dx) for Jx, dx in zip(J, (dpos, dvel, dacc)))
    df = 2.0 * np.einsum("pisa,pisak->pisk", tau, dtau)               # (P, n, S, n)
    df_end = np.concatenate([df[:, 1:, 0], np.zeros((P, 1, n))], axis=1)
    dper = (df * w[:, None]).sum(2) + 0.5 * df_end                    # (P, n, n)
    denergy = per / S + np.einsum("pi,pik->pk", H / S, dper)
    return tau, energy, dtau, denergy

