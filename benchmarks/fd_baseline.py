"""Multi-start SQP as it was before exact gradients (commit 1edd9ba, alcpso/solvers/sqp.py), kept verbatim
in substance as the baseline of benchmarks/suite.py: central-difference Jacobians (the centre and the 2n
perturbed points in one batched spline solve at every new x), both signs of every piece as separate
constraints, f unscaled. Same starts as ``alcpso.solvers.sqp.multistart`` for the same seed.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from alcpso.models import spline
from alcpso.solvers.result import FEASIBILITY_TOL
from alcpso.solvers.slsqp import one_blas_thread
from alcpso.solvers.space import box, uniform_on_simplex


class _Smooth:
    def __init__(self, problem, fd_step):
        self.p = problem
        self.step = fd_step
        lim = problem.limits
        self.V = np.asarray(lim.velocity_deg_s)[None, :, None]
        self.A = np.asarray(lim.acceleration_deg_s2)[None, :, None]
        self.J = np.asarray(lim.jerk_deg_s3)[None, :, None]
        self._x = None

    def values(self, H):
        k = spline.solve(H, self.p.waypoints)
        h = H[:, None, :]
        M0, M1 = k.M[..., :-1], k.M[..., 1:]
        v0, _ = k.velocity_bounds()
        dM = M1 - M0
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(dM != 0.0, -h * M0 / dM, 0.0)
        s = np.clip(s, 0.0, h)
        v_star = v0 + M0 * s + dM * s * s / (2.0 * h)
        pieces = [v0[..., 1:] / self.V, v_star / self.V, k.M[..., 1:-1] / self.A, dM / h / self.J]
        P = H.shape[0]
        c = [1.0 - x.reshape(P, -1) for x in pieces] + [1.0 + x.reshape(P, -1) for x in pieces]
        c.append((1.0 - H.sum(axis=1) / self.p.limits.total_time_s)[:, None])
        f = self.p.k_t * self.p.joints * H.sum(axis=1) + self.p.alpha * (1.0 - self.p.k_t) * k.jerk_integral
        return f, np.concatenate(c, axis=1)

    def _at(self, x):
        if self._x is not None and np.array_equal(x, self._x):
            return
        n = x.size
        d = self.step * np.maximum(np.abs(x), 1e-3)
        H = np.repeat(x[None, :], 2 * n + 1, axis=0)
        idx = np.arange(n)
        H[1 + idx, idx] += d
        H[1 + n + idx, idx] -= d
        f, c = self.values(H)
        self._x = x.copy()
        self._f, self._c = f[0], c[0]
        self._df = (f[1:n + 1] - f[n + 1:]) / (2.0 * d)
        self._dc = ((c[1:n + 1] - c[n + 1:]) / (2.0 * d)[:, None]).T

    def f(self, x):
        self._at(x)
        return self._f

    def df(self, x):
        self._at(x)
        return self._df

    def c(self, x):
        self._at(x)
        return self._c

    def dc(self, x):
        self._at(x)
        return self._dc


def _run(problem, settings, x0):
    s = _Smooth(problem, settings.fd_step)
    lo, hi = box(problem, settings.lo_fraction)
    x0 = np.clip(np.asarray(x0, dtype=float), lo, hi)
    with one_blas_thread():
        res = minimize(s.f, x0, jac=s.df, method="SLSQP", bounds=list(zip(lo, hi)),
                       constraints=[{"type": "ineq", "fun": s.c, "jac": s.dc}],
                       options={"maxiter": settings.maxiter, "ftol": settings.ftol})
    x = np.clip(res.x, lo, hi) if np.all(np.isfinite(res.x)) else x0
    return x, int(res.nit)


def starts_of(problem, settings, seed):
    """The starts of ``alcpso.solvers.sqp.multistart`` for this seed: uniform, then uniform on the simplex."""
    rng = np.random.default_rng(seed)
    return np.vstack([problem.uniform_start(), uniform_on_simplex(rng, settings.starts - 1, problem.intervals,
                                                                  problem.limits.total_time_s)])


def multistart(problem, settings, seed):
    """Per start: (f if feasible else inf, SLSQP iterations), over the starts of ``starts_of``."""
    out = []
    for x0 in starts_of(problem, settings, seed):
        x, nit = _run(problem, settings, x0)
        e = problem.evaluate(x[None, :])
        out.append((float(e.objective[0]) if e.max_violation[0] <= FEASIBILITY_TOL else np.inf, nit))
    return out
