"""The torque samples of the time-jerk problem (the families are in ``limits.dynamic``): joint torques
sampled on every interval of the spline, the energy integral of their squares, exact derivatives of both
in h, the torque rate at samples, and a bound on the torque and on its rate between the samples.

Torque is not piecewise polynomial (it is RNEA of the spline's q, q̇, q̈), so the solvers' rows hold it
at ``points(n)`` points per interval (s = h k / S, k = 0 .. S - 1; the next interval's first point is
this one's end), each tightened by ``MARGIN``; the check (``peaks``) bounds it in between, sampling
again where the samples cannot vouch (tests/test_torque_limits.py and tests/test_limits.py sample the
answers at 1 kHz).
"""

from __future__ import annotations

import numpy as np

POINTS = 8          # torque samples per interval, up to DENSE intervals
DENSE = 50          # from here on, fewer samples per interval (each interval is shorter), at least 2
MARGIN = 0.995      # each sample is held to MARGIN times its limit


def check_static(problem) -> None:
    """Infeasible when holding a plan point still against gravity already takes more than a joint's torque
    limit: no timing can meet it, and more plan points only add such holds (so a refinement stops too)."""
    from ..base.errors import Infeasible

    if problem.dynamics is None or problem.limits.torque_nm is None:
        return
    need = np.abs(problem.dynamics.static(problem.waypoints.T))            # (plan points, N)
    over = need > np.asarray(problem.limits.torque_nm)
    if over.any():
        k, j = np.argwhere(over)[0]
        raise Infeasible(f"no feasible point: holding plan point {k + 1} still against gravity takes "
                         f"{need[k, j]:.4g} N m at joint {j + 1}, above its torque_nm {problem.limits.torque_nm[j]:g}")


def points(intervals: int) -> int:
    """Torque samples per interval of a task with this many intervals: POINTS up to DENSE intervals, then
    fewer, about POINTS * DENSE in all, at least 2 per interval. On a UR5 path of 200 intervals, 2 samples
    instead of 8 made IPOPT's linear solves four times faster, and the check of ``peaks`` still held."""
    return int(min(POINTS, max(2, -(-POINTS * DENSE // intervals))))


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
    dynamics : alcpso.models.dynamics.ArmDynamics
    knots : alcpso.models.spline.Knots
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
    S = points(n)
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



REFINE = 4               # where the samples cannot vouch for an interval: first this many times as dense,
RATE_HZ = 1000.0          # then at this rate
CHUNK = 200_000           # torque evaluations per batch of that dense sampling


def peaks(dynamics, knots, H, tau, end_deg, limit) -> np.ndarray:
    """(P, n, N) a bound on |τ| over every interval, from the samples ``tau`` (P, n, S, N) of ``sample``.

    Between samples spaced δ apart, a function exceeds the larger of its two samples by at most
    max|τ''| δ² / 8, and max|τ''| δ² is estimated by the largest second difference of the samples (the
    interval's S samples and the next interval's first, or the resting end): bound = max|τ| + max|Δ²τ| / 8.
    Where the samples are within ``limit`` (N,) but that bound is not, in a row whose samples are all
    within their limits, the interval is sampled again at REFINE times the density, and where that is
    still not enough at ``RATE_HZ`` (at least), each bounded the same way: a trajectory whose bound is
    within its limits stays within them at 1 kHz and at any other rate (tests/test_limits.py). A row
    already outside at a sample keeps the first bound (it is infeasible either way).
    """
    P, n, S, N = tau.shape
    tail = np.broadcast_to(dynamics.static(np.asarray(end_deg, float)), (P, 1, N))
    ends = np.concatenate([tau[:, 1:, :1, :].reshape(P, n - 1, N), tail], axis=1)[:, :, None, :]
    return _vouch(np.concatenate([tau, ends], axis=2), limit, H, S,
                  lambda pos, vel, acc, jerk: dynamics.torques(pos, vel, acc), knots)


def rates(dynamics, knots, H, S: int) -> np.ndarray:
    """(P, n, S + 1, N) the torque rate dτ/dt = ∂τ/∂q q̇ + ∂τ/∂q̇ q̈ + ∂τ/∂q̈ q⃛ (N m/s) at u = k / S,
    k = 0 .. S, of every interval, each interval's own end included: the jerk, and so the rate, jumps
    at the knots."""
    P, n = H.shape
    u = np.arange(S + 1) / S
    pos, vel, acc = (_rows(x) for x in _spline_samples(knots.q, knots.M, H, u))
    jerk = np.broadcast_to(_rows(_jerks(knots.M, H)[..., None]), pos.shape)
    return _rate(dynamics, pos, vel, acc, jerk).reshape(pos.shape)


def rate_peaks(dynamics, knots, H, rate, limit) -> np.ndarray:
    """(P, n, N) a bound on |dτ/dt| over every interval from its samples (``rates``), as ``peaks``."""
    return _vouch(rate, limit, H, rate.shape[2] - 1, lambda *y: _rate(dynamics, *y), knots)


def _jerks(M, H):
    """(P, N, n) the spline's jerk on each interval."""
    return (M[..., 1:] - M[..., :-1]) / H[:, None, :]


def _rate(dynamics, pos, vel, acc, jerk):
    """dτ/dt (..., N) at joint values (..., N) and their jerk."""
    N = pos.shape[-1]
    flat = [np.reshape(x, (-1, N)) for x in (pos, vel, acc, jerk)]
    _, Jq, Jv, Ja = dynamics.derivatives(*flat[:3])
    out = sum(np.einsum("kab,kb->ka", Jx, x) for Jx, x in zip((Jq, Jv, Ja), flat[1:]))
    return out.reshape(np.shape(pos))


def _vouch(ext, limit, H, S: int, values, knots) -> np.ndarray:
    """The bound of ``peaks`` on samples ``ext`` (P, n, S + 1, N) spaced h / S apart, both ends of each
    interval included; ``values(pos, vel, acc, jerk)`` samples the function again where it must."""
    sampled = np.abs(ext).max(axis=2)
    bound = sampled + np.abs(np.diff(ext, 2, axis=2)).max(axis=2) / 8.0
    limit = np.asarray(limit, float)
    inside = (sampled <= limit).all(axis=(1, 2))                              # (P,)
    unsure = inside[:, None] & ((sampled <= limit) & (bound > limit)).any(axis=-1)   # (P, n)
    for density in ("refine", "rate"):
        if not unsure.any():
            break
        rows, cols = np.nonzero(unsure)
        h = H[rows, cols]
        counts = (np.full(h.shape, REFINE * S) if density == "refine"
                  else np.maximum(np.ceil(h * RATE_HZ).astype(int), 8)) + 1
        top, again = _dense_peaks(values, knots, H, rows, cols, counts)
        bound[rows, cols] = top
        unsure[:] = False
        unsure[rows, cols] = ((again <= limit) & (top > limit)).any(axis=-1)
    return bound


def _dense_peaks(values, knots, H, rows, cols, counts):
    """The bound of ``peaks`` and the samples' maximum, (len(rows), N) each, on the intervals (rows, cols),
    each sampled at ``counts`` points (both ends included)."""
    h = H[rows, cols]
    q, M = knots.q, knots.M
    N = q.shape[1]
    top, sampled = np.empty((rows.size, N)), np.empty((rows.size, N))
    order = np.argsort(counts, kind="stable")
    at = 0
    while at < order.size:                                                    # chunks of like sizes
        size = max(1, min(order.size - at, CHUNK // counts[order[at]]))
        pick = order[at:at + size]
        u = np.linspace(0.0, 1.0, counts[pick].max())
        r, c = rows[pick], cols[pick]
        ends = np.stack([c, c + 1], axis=-1)[:, None, :]                    # (k, 1, 2): the two knots
        qk, Mk = np.take_along_axis(q[r], ends, axis=2), np.take_along_axis(M[r], ends, axis=2)
        pos, vel, acc = _spline_samples(qk, Mk, h[pick][:, None], u)        # (k, N, 1, K)
        jerk = np.broadcast_to(_jerks(Mk, h[pick][:, None])[..., None], pos.shape)
        t = values(*(np.moveaxis(x[:, :, 0], 1, 2) for x in (pos, vel, acc, jerk)))    # (k, K, N)
        sampled[pick] = np.abs(t).max(axis=1)
        top[pick] = sampled[pick] + np.abs(np.diff(t, 2, axis=1)).max(axis=1) / 8.0
        at += size
    return top, sampled
