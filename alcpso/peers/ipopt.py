"""CasADi + IPOPT on the simultaneous formulation: the gradient-based peer of long tasks."""

from __future__ import annotations

import time

import numpy as np

from ..models import spline
from ..schema import MIN_H
from ..task.problem import TimeJerkProblem
from .optimisers import need


def casadi_ipopt(problem: TimeJerkProblem, samples: int = 10, tol: float = 1e-8,
                 max_iter: int = 3000) -> tuple[np.ndarray, int, str]:
    """CasADi + IPOPT on the simultaneous formulation with velocity sampled at ``samples`` points per
    interval (ends included), torques as ours are (``_casadi_torque_rows``); re-judge its h with
    ``problem.evaluate`` (between samples it may exceed).

    Returns
    -------
    (h, iterations, note): IPOPT's h, its iteration count, its status and the build time.

    Examples
    --------
    >>> from alcpso import load, TimeJerkProblem, peers
    >>> p = TimeJerkProblem.from_environment(load(), k_t=0.5)
    >>> h, nit, note = peers.casadi_ipopt(p)
    >>> round(float(p.evaluate(h[None]).objective[0]), 2)
    81.58
    """
    ca = need("casadi")
    t0 = time.perf_counter()
    W = problem.waypoints
    N, K = W.shape
    n = K + 1
    lim = problem.limits
    V, A, J = (np.asarray(v, float)[:, None] for v in (lim.velocity_deg_s, lim.acceleration_deg_s2,
                                                        lim.jerk_deg_s3))
    h = ca.SX.sym("h", 1, n)
    Mi = ca.SX.sym("M", N, n - 1)
    qv = ca.SX.sym("qv", N, 2)
    x = ca.vertcat(ca.vec(h), ca.vec(Mi), ca.vec(qv))
    M = ca.horzcat(ca.SX.zeros(N, 1), Mi, ca.SX.zeros(N, 1))
    q = ca.horzcat(ca.DM(W[:, :1]), qv[:, 0], ca.DM(W[:, 1:-1]), qv[:, 1], ca.DM(W[:, -1:]))
    H = ca.repmat(h, N, 1)
    M0, M1 = M[:, :-1], M[:, 1:]
    dM = M1 - M0
    v0 = (q[:, 1:] - q[:, :-1]) / H - H * (2 * M0 + M1) / 6
    v1 = (q[:, 1:] - q[:, :-1]) / H + H * (M0 + 2 * M1) / 6
    kj = problem.alpha * (1.0 - problem.k_t)
    f = problem.k_t * N * ca.sum2(h) + kj * ca.sum1(ca.sum2(dM * dM / H))
    Vc, Jc = ca.repmat(ca.DM(V), 1, n), ca.repmat(ca.DM(J), 1, n)
    rows = [(ca.horzcat(v0[:, :1], v1[:, :-1] - v0[:, 1:], v1[:, -1:]), 0.0, 0.0),
            (Jc * H - dM, 0.0, np.inf), (Jc * H + dM, 0.0, np.inf), (ca.sum2(h), -np.inf, lim.total_time_s)]
    for tau in np.linspace(0.0, 1.0, samples):
        rows.append(((v0 + H * (M0 * tau + dM * (tau * tau / 2))) / Vc, -1.0, 1.0))
    if problem.dynamics is not None:
        f = f + _casadi_torque_rows(ca, problem, q, v0, M0, dM, H, rows)
    g = ca.vertcat(*[ca.vec(r) for r, _, _ in rows])
    lbg = np.concatenate([np.full(ca.vec(r).shape[0], lo) for r, lo, _ in rows])
    ubg = np.concatenate([np.full(ca.vec(r).shape[0], hi) for r, _, hi in rows])
    amax = np.tile(A, (1, n - 1)).ravel("F")
    lbx = np.concatenate([np.full(n, MIN_H), -amax, np.full(2 * N, -np.inf)])
    ubx = np.concatenate([np.full(n, lim.total_time_s), amax, np.full(2 * N, np.inf)])
    solver = ca.nlpsol("peer", "ipopt", {"x": x, "f": f, "g": g},
                       {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": tol,
                        "ipopt.max_iter": max_iter})
    build = time.perf_counter() - t0
    h0 = problem.uniform_start()
    k = spline.solve(h0[None], W)
    x0 = np.concatenate([h0, k.M[0][:, 1:-1].ravel("F"), k.q[0][:, [1, n - 1]].ravel("F")])
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    hs = np.clip(np.array(sol["x"]).ravel()[:n], MIN_H, None)
    return hs, int(stats.get("iter_count", 0)), f"IPOPT {stats.get('return_status', '?')}, build {build:.2f} s"


def _casadi_torque_rows(ca, problem, q, v0, M0, dM, H, rows):
    """The torque rows (appended to ``rows``) and the energy term of ``casadi_ipopt``, as a CasADi user writes
    them: RNEA as an SX function (``ArmDynamics.symbolic``) at the same samples as ours (``torques.points``
    per interval, held to ``torques.MARGIN`` of the limit), mapped over the intervals; the energy by the
    same trapezoid rule. CasADi differentiates it all, exact Hessian included."""
    from ..task.torques import MARGIN, points

    n = problem.intervals
    S = points(n)
    rnea = problem.dynamics.symbolic().map(n)
    q0 = q[:, :-1]
    taus = []
    for u in np.arange(S + 1) / S:                        # the last, u = 1, only for the energy
        pos = q0 + u * H * v0 + H * H * (u * u / 2 * M0 + u ** 3 / 6 * dM)
        vel = v0 + u * H * M0 + u * u * H * dM / 2
        acc = M0 + u * dM
        taus.append(rnea(ca.vertcat(pos, vel, acc)))       # (N, n)
    if problem.torque_limited:
        T = ca.repmat(ca.DM(MARGIN * np.asarray(problem.limits.torque_nm, float)), 1, n)
        rows.extend((tau / T, -1.0, 1.0) for tau in taus[:-1])
    if problem.k_e <= 0:
        return 0.0
    w = np.ones(S + 1)
    w[0] = w[-1] = 0.5
    h = H[0, :]
    return problem.k_e * sum(wk / S * ca.sum2(h * ca.sum1(tau * tau)) for wk, tau in zip(w, taus))
