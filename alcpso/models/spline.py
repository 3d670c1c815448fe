"""Cubic spline with two virtual knots, solved for a whole batch of interval vectors at once.

Per joint the spline passes through K plan points at knots 0, 2, 3, ..., n-2, n (n = K + 1
intervals); knots 1 and n-1 are virtual: their positions are unknowns fixed by the velocity and the
acceleration at both ends, zero at rest (refs [10, 11, 14] of the paper), or the ``Ends`` given (a plan
that starts from a moving robot). Eliminating the virtual positions
leaves a tridiagonal system in the interior knot accelerations M_1..M_{n-1}, the same matrix for
every joint; it is solved by the Thomas algorithm vectorised over the batch, looping only over the
n - 1 rows. Units are whatever the plan points and h carry (degrees and seconds here).

Arrays are stored (knots, N, P): reductions over knots and joints are element-wise operations on
contiguous rows of P, and the per-particle h broadcasts along that long inner axis (the hot path of
``problem.evaluate``: solve and extrema at P = 400 took 350 us with N innermost, 190 us like this).
The properties ``q`` and ``M`` give the (P, N, knots) view.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Ends:
    """The velocity and acceleration of every joint at the start and at the end, (N,) each (zero: at rest)."""

    v0: np.ndarray
    a0: np.ndarray
    v1: np.ndarray
    a1: np.ndarray

    @property
    def at_rest(self) -> bool:
        return not any(np.any(x) for x in (self.v0, self.a0, self.v1, self.a1))

    @staticmethod
    def moving(ends: Ends | None) -> Ends | None:
        """None at rest: the arithmetic of a rest-to-rest spline stays what it was, bit for bit."""
        return None if ends is None or ends.at_rest else ends


def _plan_knots(W: np.ndarray, n: int) -> np.ndarray:
    """(n + 1, N) knot positions with the virtual knots provisionally at their neighbouring plan points."""
    qb = np.empty((n + 1, W.shape[0]))
    qb[0], qb[1], qb[n - 1], qb[n] = W[:, 0], W[:, 0], W[:, -1], W[:, -1]
    qb[2:n - 1] = W[:, 1:-1].T
    return qb


def _virtual_base(qb: np.ndarray, ends: Ends | None, h0, hl) -> np.ndarray:
    """The virtual knots' parts that do not depend on M: q_1 = q_0 + h_0 v_0 + h_0^2 a_0 / 3 (+ h_0^2 M_1 / 6)
    and q_{n-1} = q_n - h_l v_1 + h_l^2 a_1 / 3 (+ h_l^2 M_{n-1} / 6); (n + 1, N, P)."""
    n = qb.shape[0] - 1
    q = np.repeat(qb[:, :, None], np.size(h0), axis=2)
    if ends is not None:
        q[1] += ends.v0[:, None] * h0 + ends.a0[:, None] * (h0 * h0 / 3.0)
        q[n - 1] += -ends.v1[:, None] * hl + ends.a1[:, None] * (hl * hl / 3.0)
    return q


@dataclass(frozen=True)
class Knots:
    """Solved splines for a batch: knot times, positions (virtual ones filled in), accelerations."""

    h: np.ndarray    # (P, n) interval durations
    qk: np.ndarray   # (n + 1, N, P) knot positions, virtual knots included
    Mk: np.ndarray   # (n + 1, N, P) knot accelerations (second derivatives); first and last are 0

    @property
    def q(self) -> np.ndarray:
        """(P, N, n + 1) knot positions."""
        return self.qk.transpose(2, 1, 0)

    @property
    def M(self) -> np.ndarray:
        """(P, N, n + 1) knot accelerations."""
        return self.Mk.transpose(2, 1, 0)

    @property
    def t(self) -> np.ndarray:
        """(P, n + 1) knot times, starting at 0."""
        return np.concatenate([np.zeros((self.h.shape[0], 1)), np.cumsum(self.h, axis=1)], axis=1)

    @property
    def jerk(self) -> np.ndarray:
        """(P, N, n) jerk, constant on each interval."""
        return (np.diff(self.Mk, axis=0) / self.h.T[:, None, :]).transpose(2, 1, 0)

    @property
    def jerk_integral(self) -> np.ndarray:
        """(P,) sum over joints and intervals of (M_{i+1} - M_i)^2 / h_i, i.e. the integral of jerk^2."""
        return self.extrema()[3]

    def extrema(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """max|v|, max|a|, max|jerk| per joint, each (P, N), and the jerk integral (P,), in one pass.

        The velocity is continuous, so its values at the knots are the left-end values v0 of the intervals
        and the end velocity, which is given (zero at rest; ``problem.check_ends`` keeps it within its
        limit). Inside an interval it peaks where the acceleration crosses zero,
        at s* = h M_i / (M_i - M_{i+1}); s* is clamped into [0, h] rather than masked (a random mask
        costs numpy a branch per element, several times the arithmetic), so an interval without a
        crossing gives back an end value, and M_i = M_{i+1} (s* NaN or infinite) gives an end too.
        """
        h = self.h.T[:, None, :]                      # (n, 1, P)
        inv_h = 1.0 / h
        M0, M1 = self.Mk[:-1], self.Mk[1:]
        dM = M1 - M0
        jerk = dM * inv_h
        w = dM * jerk                                 # dM^2 / h, then scratch
        # Reduce over knots first (row by row), then joints: the same summation order for any P.
        jerk_integral = w.sum(axis=0).sum(axis=0)
        v0 = self.qk[1:] - self.qk[:-1]
        v0 *= inv_h
        np.add(M0, M0, out=w)
        w += M1
        w *= h
        w *= 1.0 / 6.0
        v0 -= w                                       # v0 = (q1 - q0) / h - h (2 M0 + M1) / 6
        with np.errstate(divide="ignore", invalid="ignore"):
            np.divide(M0, dM, out=w)                  # -s* / h
        np.fmin(np.fmax(-w, 0.0), 1.0, out=w)         # fmax/fmin take 0 for NaN
        w *= h                                        # s* clamped into [0, h]
        s = w.copy()
        w *= jerk
        w *= 0.5
        w += M0
        w *= s
        w += v0                                       # v(s*) = v0 + s* (M0 + jerk s* / 2)
        np.abs(w, out=w)
        np.abs(v0, out=v0)
        np.maximum(v0, w, out=v0)
        np.abs(jerk, out=jerk)
        return (v0.max(axis=0).T, np.abs(self.Mk).max(axis=0).T, jerk.max(axis=0).T, jerk_integral)

    def velocity_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Velocity at the left and the right end of every interval, (P, N, n) each."""
        h = self.h.T[:, None, :]
        M0, M1 = self.Mk[:-1], self.Mk[1:]
        v0 = (self.qk[1:] - self.qk[:-1]) / h - h * (2.0 * M0 + M1) / 6.0
        return v0.transpose(2, 1, 0), (v0 + h * (M0 + M1) / 2.0).transpose(2, 1, 0)

    def coefficients(self) -> np.ndarray:
        """(P, 4, n, N) power-basis coefficients per interval, highest power first (scipy PPoly layout)."""
        h = self.h.T[:, None, :]
        q0, q1 = self.qk[:-1], self.qk[1:]
        M0, M1 = self.Mk[:-1], self.Mk[1:]
        c = np.stack([(M1 - M0) / (6.0 * h), M0 / 2.0, (q1 - q0) / h - h * (2.0 * M0 + M1) / 6.0, q0])
        return c.transpose(3, 0, 1, 2)


def solve(H: np.ndarray, waypoints: np.ndarray, ends: Ends | None = None) -> Knots:
    """Solve the virtual-knot spline for every row of H.

    H: (P, n) positive interval durations; waypoints: (N, K) plan points, K = n - 1 >= 2; ends: the start
    and end states (default: at rest).
    """
    ends = Ends.moving(ends)
    H = np.asarray(H, dtype=float)
    W = np.asarray(waypoints, dtype=float)
    P, n = H.shape
    N, K = W.shape
    if n != K + 1:
        raise ValueError(f"h needs {K + 1} intervals for {K} plan points, got {n}")
    m = n - 1                                   # unknowns M_1 .. M_{n-1}
    Ht = np.ascontiguousarray(H.T)              # (n, P): rows are contiguous below
    inv_h = 1.0 / Ht
    h0, hl = Ht[0], Ht[-1]

    # Knot positions with the virtual knots provisionally at their neighbouring plan points;
    # their M-dependent parts are moved into the matrix below.
    qb = _plan_knots(W, n)
    if ends is None:
        slope = np.diff(qb, axis=0)[:, :, None] * inv_h[:, None, :]       # (n, N, P)
    else:
        qv = _virtual_base(qb, ends, h0, hl)
        slope = np.diff(qv, axis=0) * inv_h[:, None, :]
    rhs = slope[1:] - slope[:-1]                                       # (m, N, P)
    rhs *= 6.0
    if ends is not None:                         # h_0 M_0 and h_l M_n of the first and last rows, known
        rhs[0] -= ends.a0[:, None] * h0
        rhs[-1] -= ends.a1[:, None] * hl

    sub = Ht[:-1].copy()                        # coefficient of M_{k-1} in row k (sub[0] unused)
    diag = 2.0 * (Ht[:-1] + Ht[1:])
    sup = Ht[1:].copy()                         # coefficient of M_{k+1} in row k (sup[-1] unused)
    # q_1 = q_0 + M_1 h_0^2 / 6 and q_{n-1} = q_n + M_{n-1} h_{n-1}^2 / 6 (zero end velocity).
    diag[0] += h0 + h0 * h0 * inv_h[1]
    diag[-1] += hl + hl * hl * inv_h[-2]
    if m > 1:
        sub[1] -= h0 * h0 * inv_h[1]
        sup[-2] -= hl * hl * inv_h[-2]

    # Thomas algorithm, vectorised over joints (N) and particles (P); rhs is overwritten by d'.
    cp = np.empty((m, P))
    inv = 1.0 / diag[0]
    cp[0] = sup[0] * inv
    rhs[0] *= inv
    for r in range(1, m):
        inv = 1.0 / (diag[r] - sub[r] * cp[r - 1])
        cp[r] = sup[r] * inv
        rhs[r] -= sub[r] * rhs[r - 1]
        rhs[r] *= inv
    Mk = np.empty((n + 1, N, P))
    Mk[0] = Mk[n] = 0.0
    if ends is not None:
        Mk[0], Mk[n] = ends.a0[:, None], ends.a1[:, None]
    Mk[m] = rhs[m - 1]
    for r in range(m - 2, -1, -1):
        np.subtract(rhs[r], cp[r] * Mk[r + 2], out=Mk[r + 1])

    qk = qv if ends is not None else np.repeat(qb[:, :, None], P, axis=2)
    qk[1] += Mk[1] * (h0 * h0 * (1.0 / 6.0))
    qk[n - 1] += Mk[n - 1] * (hl * hl * (1.0 / 6.0))
    return Knots(h=H, qk=qk, Mk=Mk)


def tangent(H: np.ndarray, waypoints: np.ndarray, dH: np.ndarray | None = None,
            ends: Ends | None = None) -> tuple[Knots, np.ndarray, np.ndarray]:
    """The spline of every row of H and its derivatives along directions dH, exactly.

    The interior accelerations solve A(h) M = b(h); differentiating gives A dM = db - dA M, so every
    direction costs one more right-hand side of the same tridiagonal system (its Thomas factorisation
    is shared), not a finite difference. The virtual knots' positions follow from M and h.

    Parameters
    ----------
    H : (P, n) array
        Positive interval durations.
    waypoints : (N, K) array
        Plan points, K = n - 1.
    dH : (D, P, n) array, optional
        Directions; default: the n unit vectors (D = n), i.e. the Jacobian with respect to h.

    Returns
    -------
    knots : Knots
        As ``solve(H, waypoints)``.
    dqk, dMk : (D, n + 1, N, P) arrays
        Derivatives of the knot positions and accelerations along each direction.

    Examples
    --------
    >>> import numpy as np
    >>> W = np.array([[0.0, 10.0, 5.0]])
    >>> H = np.array([[1.0, 2.0, 1.5, 1.0]])
    >>> k, dq, dM = tangent(H, W)
    >>> e = 1e-6
    >>> fd = (solve(H + [[e, 0, 0, 0]], W).Mk - solve(H - [[e, 0, 0, 0]], W).Mk) / (2 * e)
    >>> bool(np.allclose(dM[0], fd, atol=1e-6))
    True
    """
    ends = Ends.moving(ends)
    H = np.asarray(H, dtype=float)
    single = H.shape[0] == 1
    knots = solve_single(H, waypoints, ends) if single else solve(H, waypoints, ends)
    W = np.asarray(waypoints, dtype=float)
    P, n = H.shape
    N = W.shape[0]
    m = n - 1
    if dH is None:
        dH = np.broadcast_to(np.eye(n)[:, None, :], (n, P, n))
    dH = np.asarray(dH, dtype=float)
    D = dH.shape[0]
    Ht = H.T                                        # (n, P)
    dHt = dH.transpose(0, 2, 1)                     # (D, n, P)
    h0, hl, h1, hm = Ht[0], Ht[-1], Ht[1], Ht[-2]
    d0, dl, d1, dm = dHt[:, 0], dHt[:, -1], dHt[:, 1], dHt[:, -2]

    # The matrix (as in solve) and the derivatives of its entries.
    sub = Ht[:-1].copy()
    diag = 2.0 * (Ht[:-1] + Ht[1:])
    sup = Ht[1:].copy()
    dsub = dHt[:, :-1].copy()
    ddiag = 2.0 * (dHt[:, :-1] + dHt[:, 1:])
    dsup = dHt[:, 1:].copy()
    g0 = h0 * h0 / h1                               # h0^2 / h1 and its differential
    dg0 = 2.0 * h0 * d0 / h1 - g0 * d1 / h1
    gl = hl * hl / hm
    dgl = 2.0 * hl * dl / hm - gl * dm / hm
    diag[0] += h0 + g0
    ddiag[:, 0] += d0 + dg0
    diag[-1] += hl + gl
    ddiag[:, -1] += dl + dgl
    if m > 1:
        sub[1] -= g0
        dsub[:, 1] -= dg0
        sup[-2] -= gl
        dsup[:, -2] -= dgl

    # Right-hand side b = 6 (slope_{r+1} - slope_r), slope_i = dq_i / h_i with fixed plan-point steps.
    qb = _plan_knots(W, n)
    slope = np.diff(qb, axis=0)[:, :, None] / Ht[:, None, :]              # (n, N, P)
    if ends is not None:
        slope = np.diff(_virtual_base(qb, ends, h0, hl), axis=0) / Ht[:, None, :]
    dslope = -slope[None] * (dHt / Ht[None])[:, :, None, :]                # (D, n, N, P)
    if ends is not None:    # the virtual knots' base moves with h_0 and h_l: dq_1 = (v_0 + 2 h_0 a_0 / 3) dh_0
        dq1 = (ends.v0[:, None] + ends.a0[:, None] * (2.0 * h0 / 3.0))[None] * d0[:, None, :]     # (D, N, P)
        dql = (-ends.v1[:, None] + ends.a1[:, None] * (2.0 * hl / 3.0))[None] * dl[:, None, :]
        dslope[:, 0] += dq1 / h0
        dslope[:, 1] -= dq1 / h1
        dslope[:, n - 2] += dql / hm
        dslope[:, n - 1] -= dql / hl
    R = 6.0 * (dslope[:, 1:] - dslope[:, :-1])                             # (D, m, N, P)
    if ends is not None:
        R[:, 0] -= ends.a0[None, :, None] * d0[:, None, :]
        R[:, -1] -= ends.a1[None, :, None] * dl[:, None, :]
    Mi = knots.Mk                                                          # (n + 1, N, P)
    R -= ddiag[:, :, None, :] * Mi[None, 1:n]
    R[:, 1:] -= dsub[:, 1:, None, :] * Mi[None, 1:n - 1]
    R[:, :-1] -= dsup[:, :-1, None, :] * Mi[None, 2:n]

    dMk = np.zeros((D, n + 1, N, P))
    if single:                                   # one LAPACK call for every direction and joint
        from scipy.linalg.lapack import dgtsv

        rhs = R[..., 0].transpose(1, 0, 2).reshape(m, D * N)
        x = dgtsv(sub[1:, 0], diag[:, 0], sup[:-1, 0], rhs)[3]
        dMk[:, 1:n, :, 0] = x.reshape(m, D, N).transpose(1, 0, 2)
        return knots, _virtual_tangent(knots, dMk, h0, hl, d0, dl, ends), dMk

    # Thomas algorithm on the same matrix, every direction and joint a right-hand side.
    cp = np.empty((m, P))
    inv = np.empty((m, P))
    inv[0] = 1.0 / diag[0]
    cp[0] = sup[0] * inv[0]
    for r in range(1, m):
        inv[r] = 1.0 / (diag[r] - sub[r] * cp[r - 1])
        cp[r] = sup[r] * inv[r]
    R[:, 0] *= inv[0][None, None]
    for r in range(1, m):
        R[:, r] -= sub[r] * R[:, r - 1]
        R[:, r] *= inv[r]
    dMk[:, m] = R[:, m - 1]
    for r in range(m - 2, -1, -1):
        dMk[:, r + 1] = R[:, r] - cp[r] * dMk[:, r + 2]
    return knots, _virtual_tangent(knots, dMk, h0, hl, d0, dl, ends), dMk


def _virtual_tangent(knots: Knots, dMk, h0, hl, d0, dl, ends: Ends | None = None) -> np.ndarray:
    """d qk: only the virtual knots move, q_1 = q_0 + M_1 h_0^2 / 6 and q_{n-1} = q_n + M_{n-1} h_{n-1}^2 / 6
    (plus the ends' terms of ``_virtual_base``)."""
    n = dMk.shape[1] - 1
    Mi = knots.Mk
    dqk = np.zeros_like(dMk)
    dqk[:, 1] = dMk[:, 1] * (h0 * h0 / 6.0) + Mi[1][None] * (h0 * d0 / 3.0)[:, None, :]
    dqk[:, n - 1] = dMk[:, n - 1] * (hl * hl / 6.0) + Mi[n - 1][None] * (hl * dl / 3.0)[:, None, :]
    if ends is not None:
        dqk[:, 1] += (ends.v0[:, None] + ends.a0[:, None] * (2.0 * h0 / 3.0))[None] * d0[:, None, :]
        dqk[:, n - 1] += (-ends.v1[:, None] + ends.a1[:, None] * (2.0 * hl / 3.0))[None] * dl[:, None, :]
    return dqk


def solve_single(H: np.ndarray, waypoints: np.ndarray, ends: Ends | None = None) -> Knots:
    """``solve`` for one interval vector (H of shape (1, n)) by one LAPACK call (dgtsv).

    SLSQP evaluates one h at a time, where the Thomas loop's per-row numpy overhead is most of the
    cost (circle_49: about 0.5 ms); LAPACK's tridiagonal solver does the same system in one call.
    The result equals ``solve``'s to rounding (not bit for bit), so ``evaluate`` keeps ``solve``.
    """
    from scipy.linalg.lapack import dgtsv

    ends = Ends.moving(ends)
    H = np.asarray(H, dtype=float)
    W = np.asarray(waypoints, dtype=float)
    if H.ndim != 2 or H.shape[0] != 1:
        raise ValueError(f"solve_single takes one row of h, got shape {H.shape}")
    n = H.shape[1]
    N, K = W.shape
    if n != K + 1:
        raise ValueError(f"h needs {K + 1} intervals for {K} plan points, got {n}")
    h = H[0]
    m = n - 1
    qb = _plan_knots(W, n)
    if ends is not None:
        qb = _virtual_base(qb, ends, h[:1], h[-1:])[:, :, 0]
    slope = np.diff(qb, axis=0) / h[:, None]                          # (n, N)
    rhs = 6.0 * (slope[1:] - slope[:-1])                               # (m, N)
    if ends is not None:
        rhs[0] -= ends.a0 * h[0]
        rhs[-1] -= ends.a1 * h[-1]
    g0, gl = h[0] * h[0] / h[1], h[-1] * h[-1] / h[-2]
    lower = h[1:m].copy()                                              # row r + 1's coefficient of M_r
    upper = h[1:m].copy()                                              # row r's coefficient of M_{r+2}
    diag = 2.0 * (h[:-1] + h[1:])
    diag[0] += h[0] + g0
    diag[-1] += h[-1] + gl
    if m > 1:
        lower[0] -= g0
        upper[-1] -= gl
    M = dgtsv(lower, diag, upper, rhs)[3]                              # (m, N)
    Mk = np.zeros((n + 1, N, 1))
    Mk[1:n, :, 0] = M
    if ends is not None:
        Mk[0, :, 0], Mk[n, :, 0] = ends.a0, ends.a1
    qk = np.repeat(qb[:, :, None], 1, axis=2).copy()
    qk[1, :, 0] += M[0] * (h[0] * h[0] / 6.0)
    qk[n - 1, :, 0] += M[-1] * (h[-1] * h[-1] / 6.0)
    return Knots(h=H, qk=qk, Mk=Mk)
