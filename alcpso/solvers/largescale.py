"""The large-scale path of the recommended solver: a sparse polynomial NLP with exact derivatives, solved by
IPOPT in one run.

Why: dense SLSQP on h alone does O(n^3) work per iteration on a dense Jacobian of about 4 N n rows. With
the knot velocities and accelerations as variables every condition touches one interval, so a sparse
interior-point method does O(n) work per iteration. IPOPT comes with casadi's wheel (MUMPS included;
cyipopt has no wheel). The derivatives are written out here in numpy and handed to IPOPT through
casadi callbacks: CasADi's own symbolic derivatives of the same kind of NLP took 1 to 3 s to build at
1000 intervals, longer than most solves.

Variables: the n durations h; per joint the knot velocities v and accelerations M (zero at both ends),
the two virtual knot positions, and at every interior knot an angle theta in [0, pi/2] with
v = -V cos(2 theta), whose cosine and sine give the square roots of both velocity margins:
a+ = sqrt(1 - v / V) = sqrt(2) cos(theta) and a- = sqrt(1 + v / V) = sqrt(2) sin(theta); the running sums
c_i = h_0 + ... + h_i (so that sum(h) <= T_m is a bound on c_{n-1} and no row is dense). Rows, per
interval and joint:

- the spline: q_{i+1} - q_i - h v_i - h^2 (2 M_i + M_{i+1}) / 6 = 0 and
  v_{i+1} - v_i - h (M_i + M_{i+1}) / 2 = 0;
- acceleration: |M| <= A, bounds; jerk: J h -/+ (M_{i+1} - M_i) >= 0;
- velocity, exactly and everywhere: v / V + cos(2 theta) = 0 at the knots (theta's bounds are |v| <= V)
  and, inside the interval, the velocity is a quadratic whose Bernstein coefficients over the interval
  give the margin polynomial V -/+ v(t) the coefficients (a0^2, a0^2 -/+ M_i h / (2 V), a1^2) (in units
  of V). A quadratic with Bernstein coefficients (p, r, s) is >= 0 on its interval if and only if
  p, s >= 0 and r + sqrt(p s) >= 0, here a0^2 -/+ M_i h / (2 V) + a0 a1 >= 0. No samples, no cuts.

One angle instead of the two roots a+, a- (each with its own row 1 -/+ v / V = a^2) takes a variable and
a row per joint and knot out of the KKT system: 25 to 30 % less time per IPOPT iteration at 400 x 6, the
same iterations (benchmarks/scaling.py; docs/solvers.md).

Tried and left out: the velocity as v = V (1 - a+^2) instead of a variable (a third fewer KKT rows, but
the spline rows lose their slope in v where a+ = 0, at every knot on the limit: IPOPT failed to converge
from 4 of 12 starts on the circle at 400 intervals, K_T = 1); a jerk variable j with j h = dM (2 to 7
times the iterations on the circle); the jerk as one two-sided row |dM / (J h)| <= 1 (no faster per
iteration; 103 instead of 34 iterations on the random task at 400 intervals, K_T = 1); separate root
copies for each end of each interval (so that no root couples two intervals: no faster per iteration);
IPOPT's tol 1e-9 (its barrier then goes down to 1e-10 and failed from 2 of those 12 starts).

The limits are shrunk by ``margin`` (relative) in the NLP; the answer is re-judged by
``problem.evaluate`` and, if it is still a hair outside, pulled inside by the time scaling h -> c h.
Memory is O(n): every array is a fixed multiple of n N.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np

from .. import spline
from ..errors import InputError
from ..problem import TimeJerkProblem
from ..schema import MIN_H

STRICT = 1e-7                  # max violation of the exact check that counts as feasible
BYTES_PER_UNIT = 30_000        # peak bytes per interval and joint (numpy, IPOPT, MUMPS): measured 17 kB
BASE_BYTES = 200e6             # the interpreter, numpy, casadi
PROGRESS_S = 3.0               # a progress line on stderr every this many seconds
FLOOR = 0.1                    # the least velocity margin a start gets (see Nlp.x0)
SIDES = (1.0, -1.0)            # the upper (v <= V) and the lower (v >= -V) velocity limit


def available() -> bool:
    """Whether casadi (with its bundled IPOPT) can be imported."""
    import importlib.util

    return importlib.util.find_spec("casadi") is not None


def memory_estimate(intervals: int, joints: int) -> float:
    """Bytes the large-scale path needs for a task of this size (linear in intervals x joints)."""
    return BASE_BYTES + BYTES_PER_UNIT * float(intervals) * float(joints)


def available_memory() -> float:
    """Bytes of memory available now (MemAvailable of /proc/meminfo; +inf where it cannot be read)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f.read(1 << 16).splitlines():
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    return float("inf")


def check_memory(intervals: int, joints: int, available_bytes: float | None = None) -> None:
    """Refuse, before any work, a task whose estimated memory exceeds what is available (one line)."""
    need = memory_estimate(intervals, joints)
    have = available_memory() if available_bytes is None else available_bytes
    if need > have:
        raise InputError(f"the task ({intervals} intervals x {joints} joints) needs about {need / 1e9:.1f} GB "
                         f"for the large-scale solver, {have / 1e9:.1f} GB available: use fewer plan points")


@dataclass(frozen=True)
class Answer:
    """What ``run`` found: h and its exact record."""

    h: np.ndarray
    objective: float
    max_violation: float
    build_s: float
    solve_s: float
    iterations: int                # over every start tried
    status: str
    scaled: float = 1.0
    starts: int = 1


def start_h(problem: TimeJerkProblem, fill: float) -> np.ndarray:
    """A start shaped like the plan: h_i proportional to the slowest joint's step |dq| / V (the two
    virtual knots split the first and the last step), plus a floor, summing to fill * T_m."""
    W = problem.waypoints
    V = np.asarray(problem.limits.velocity_deg_s, float)[:, None]
    step = (np.abs(np.diff(W, axis=1)) / V).max(axis=0)
    h = np.concatenate([[step[0] / 2, step[0] / 2], step[1:-1], [step[-1] / 2, step[-1] / 2]])
    h = h + 0.1 * h.mean() + 1e-12
    return h * (fill * problem.limits.total_time_s / h.sum())


def starts(problem: TimeJerkProblem) -> list[np.ndarray]:
    """The uniform start, then the plan-shaped one at 0.8 T_m (tried only if IPOPT fails from the first).

    From 12 starts (plan-shaped, smoothed, uniform; 0.6 to 1 T_m) on the circle and the random task at
    400 intervals and K_T = 1, every solve reached the same optimum; the uniform one took 55 and 34
    iterations, the others 28 to 308.
    """
    return [problem.uniform_start(), start_h(problem, 0.8)]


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


class Nlp:
    """The NLP of one task: its variables' layout, bounds, and values and exact derivatives in numpy.

    Index arrays map (joint, knot) or (joint, interval) to a variable or a row; -1 marks a fixed value
    (the zero end velocities and accelerations, the plan points, the angles (pi/4, v = 0) at the resting ends).
    """

    def __init__(self, problem: TimeJerkProblem, margin: float):
        W = problem.waypoints
        N, K = W.shape
        n = K + 1
        self.problem, self.W, self.N, self.n = problem, W, N, n
        lim = problem.limits
        shrink = 1.0 - margin
        self.V = np.asarray(lim.velocity_deg_s, float)[:, None] * shrink
        self.A = np.asarray(lim.acceleration_deg_s2, float)[:, None] * shrink
        self.J = np.asarray(lim.jerk_deg_s3, float)[:, None] * shrink
        self.T = lim.total_time_s
        self.kt, self.kj = problem.k_t, problem.alpha * (1.0 - problem.k_t)

        def block(count, shape, order):
            nonlocal k
            idx = k + np.arange(count).reshape(shape).transpose(order)
            k += count
            return idx

        k = 0
        self.ih = block(n, (n,), (0,))
        inner = N * (n - 1)
        self.iM = np.full((N, n + 1), -1)
        self.iM[:, 1:-1] = block(inner, (n - 1, N), (1, 0))
        self.iv = np.full((N, n + 1), -1)
        self.iv[:, 1:-1] = block(inner, (n - 1, N), (1, 0))
        self.iq = np.full((N, n + 1), -1)
        self.iq[:, [1, n - 1]] = block(2 * N, (2, N), (1, 0))
        self.ia = np.full((N, n + 1), -1)
        self.ia[:, 1:-1] = block(inner, (n - 1, N), (1, 0))
        self.ic = block(n, (n,), (0,))
        self.nx = k
        k = 0
        self.r_pos = block(N * n, (n, N), (1, 0))
        self.r_vel = block(N * n, (n, N), (1, 0))
        self.r_sum = block(n, (n,), (0,))
        self.r_root = block(inner, (n - 1, N), (1, 0))
        self.r_jerk = block(2 * N * n, (2, n, N), (0, 2, 1))
        self.r_peak = block(2 * N * n, (2, n, N), (0, 2, 1))
        self.ng = k
        equalities = 2 * N * n + n + inner
        self.lbg = np.zeros(self.ng)
        self.ubg = np.concatenate([np.zeros(equalities), np.full(self.ng - equalities, np.inf)])
        self.lbx = np.full(self.nx, -np.inf)
        self.ubx = np.full(self.nx, np.inf)
        self.lbx[self.ih], self.ubx[self.ih] = MIN_H, self.T
        self.lbx[self.ic], self.ubx[self.ic] = 0.0, self.T
        inside = self.iM >= 0
        A = np.broadcast_to(self.A, self.iM.shape)[inside]
        self.lbx[self.iM[inside]], self.ubx[self.iM[inside]] = -A, A
        self.lbx[self.ia[self.ia >= 0]], self.ubx[self.ia[self.ia >= 0]] = 0.0, np.pi / 2
        rows, cols, _ = self._jacobian_terms(self._blank(), structure=True)
        self.jac_keep, self.jac_slot, self.jac_nnz, self.jac_colind, self.jac_row = _csc(
            rows, cols, (self.ng, self.nx))
        rows, cols, _ = self._hessian_terms(self._blank(), 1.0, np.ones(self.ng), structure=True)
        self.hess_keep, self.hess_slot, self.hess_nnz, self.hess_colind, self.hess_row = _csc(
            rows, cols, (self.nx, self.nx), upper=True)

    def _blank(self) -> np.ndarray:
        x = np.zeros(self.nx)
        x[self.ih] = 1.0
        return x

    def unpack(self, x: np.ndarray):
        """(h, M, v, q, a, c) of x: M, v, q and the angles a of shape (N, n + 1), fixed values filled in."""
        N, n = self.N, self.n
        M = np.where(self.iM >= 0, x[self.iM], 0.0)
        v = np.where(self.iv >= 0, x[self.iv], 0.0)
        q = np.empty((N, n + 1))
        q[:, 0], q[:, 2:n - 1], q[:, n] = self.W[:, 0], self.W[:, 1:-1], self.W[:, -1]
        q[:, [1, n - 1]] = x[self.iq[:, [1, n - 1]]]
        a = np.where(self.ia >= 0, x[self.ia], np.pi / 4)
        return x[self.ih], M, v, q, a, x[self.ic]

    def objective(self, x: np.ndarray) -> float:
        h, M, *_ = self.unpack(x)
        d = np.diff(M, axis=1)
        return float(self.kt * self.N * h.sum() + self.kj * (d * d / h).sum())

    def gradient(self, x: np.ndarray) -> np.ndarray:
        h, M, *_ = self.unpack(x)
        d = np.diff(M, axis=1)
        out = np.zeros(self.nx)
        out[self.ih] = self.kt * self.N - self.kj * (d * d).sum(axis=0) / (h * h)
        t = 2.0 * self.kj * d / h
        gM = np.zeros_like(M)
        gM[:, 1:] += t
        gM[:, :-1] -= t
        inside = self.iM >= 0
        out[self.iM[inside]] = gM[inside]
        return out

    def constraints(self, x: np.ndarray) -> np.ndarray:
        h, M, v, q, a, c = self.unpack(x)
        M0, M1, v0 = M[:, :-1], M[:, 1:], v[:, :-1]
        out = np.empty(self.ng)
        out[self.r_pos] = q[:, 1:] - q[:, :-1] - h * v0 - h * h * (2 * M0 + M1) / 6
        out[self.r_vel] = v[:, 1:] - v0 - h * (M0 + M1) / 2
        out[self.r_sum] = c - np.concatenate([[0.0], c[:-1]]) - h
        out[self.r_root] = v[:, 1:-1] / self.V + np.cos(2 * a[:, 1:-1])
        for k, s in enumerate(SIDES):
            out[self.r_jerk[k]] = self.J * h - s * (M1 - M0)
            r = _roots(a, k)[0]
            a0, a1 = r[:, :-1], r[:, 1:]
            out[self.r_peak[k]] = a0 * a0 - s * M0 * h / (2 * self.V) + a0 * a1
        return out

    def _jacobian_terms(self, x: np.ndarray, structure: bool = False):
        """The Jacobian's entries as (rows, cols, values), concatenated in one fixed order."""
        h, M, v, q, a, c = self.unpack(x)
        M0, M1, v0 = M[:, :-1], M[:, 1:], v[:, :-1]
        iM0, iM1, iv0, iv1 = self.iM[:, :-1], self.iM[:, 1:], self.iv[:, :-1], self.iv[:, 1:]
        ih = np.broadcast_to(self.ih, (self.N, self.n))
        terms = [(self.r_pos, self.iq[:, 1:], 1.0), (self.r_pos, self.iq[:, :-1], -1.0),
                 (self.r_pos, ih, -v0 - h * (2 * M0 + M1) / 3), (self.r_pos, iv0, -h),
                 (self.r_pos, iM0, -h * h / 3), (self.r_pos, iM1, -h * h / 6),
                 (self.r_vel, iv1, 1.0), (self.r_vel, iv0, -1.0), (self.r_vel, ih, -(M0 + M1) / 2),
                 (self.r_vel, iM0, -h / 2), (self.r_vel, iM1, -h / 2),
                 (self.r_sum, self.ic, 1.0), (self.r_sum[1:], self.ic[:-1], -1.0), (self.r_sum, self.ih, -1.0)]
        ia = self.ia
        terms += [(self.r_root, self.iv[:, 1:-1], 1.0 / self.V),
                  (self.r_root, ia[:, 1:-1], -2 * np.sin(2 * a[:, 1:-1]))]
        for k, s in enumerate(SIDES):
            r, dr, _ = _roots(a, k)
            a0, a1 = r[:, :-1], r[:, 1:]
            terms += [(self.r_jerk[k], ih, self.J), (self.r_jerk[k], iM1, -s), (self.r_jerk[k], iM0, s),
                      (self.r_peak[k], ia[:, :-1], (2 * a0 + a1) * dr[:, :-1]),
                      (self.r_peak[k], ia[:, 1:], a0 * dr[:, 1:]),
                      (self.r_peak[k], iM0, -s * h / (2 * self.V)), (self.r_peak[k], ih, -s * M0 / (2 * self.V))]
        return _flatten(terms, structure)

    def _hessian_terms(self, x: np.ndarray, sigma: float, lam: np.ndarray, structure: bool = False):
        """The Hessian of sigma f + lam' g as (rows, cols, values), either triangle, in one fixed order."""
        h, M, _, _, a, _ = self.unpack(x)
        M0, M1 = M[:, :-1], M[:, 1:]
        d = M1 - M0
        iM0, iM1, iv0 = self.iM[:, :-1], self.iM[:, 1:], self.iv[:, :-1]
        ih = np.broadcast_to(self.ih, (self.N, self.n))
        w = sigma * self.kj * 2.0                      # d^2/h: [2/h, -2d/h^2; -2d/h^2, 2d^2/h^3] in (d, h)
        lp, lv = lam[self.r_pos], lam[self.r_vel]
        terms = [(iM1, iM1, w / h), (iM0, iM0, w / h), (iM0, iM1, -w / h),
                 (iM1, ih, -w * d / h ** 2), (iM0, ih, w * d / h ** 2), (ih, ih, w * d * d / h ** 3),
                 (ih, ih, -lp * (2 * M0 + M1) / 3), (ih, iv0, -lp), (ih, iM0, -lp * 2 * h / 3),
                 (ih, iM1, -lp * h / 3), (ih, iM0, -lv / 2), (ih, iM1, -lv / 2)]
        ia = self.ia
        terms += [(ia[:, 1:-1], ia[:, 1:-1], -4 * np.cos(2 * a[:, 1:-1]) * lam[self.r_root])]
        for k, s in enumerate(SIDES):
            lk = lam[self.r_peak[k]]
            r, dr, ddr = _roots(a, k)
            a0, a1, d0, d1 = r[:, :-1], r[:, 1:], dr[:, :-1], dr[:, 1:]
            # g = a0^2 + a0 a1 (+ linear terms) as a function of the angles at both ends
            terms += [(ia[:, :-1], ia[:, :-1], lk * (2 * d0 * d0 + (2 * a0 + a1) * ddr[:, :-1])),
                      (ia[:, :-1], ia[:, 1:], lk * d0 * d1), (ia[:, 1:], ia[:, 1:], lk * a0 * ddr[:, 1:]),
                      (iM0, ih, -s * lk / (2 * self.V))]
        return _flatten(terms, structure)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """The Jacobian's nonzeros in its CSC order."""
        return np.bincount(self.jac_slot, self._jacobian_terms(x)[2][self.jac_keep], self.jac_nnz)

    def hessian(self, x: np.ndarray, sigma: float, lam: np.ndarray) -> np.ndarray:
        """The upper triangle's nonzeros of the Lagrangian's Hessian in its CSC order."""
        return np.bincount(self.hess_slot, self._hessian_terms(x, sigma, lam)[2][self.hess_keep], self.hess_nnz)

    def x0(self, h0: np.ndarray) -> np.ndarray:
        """The NLP's start at durations h0: the spline of h0 fills the knots; each angle starts where both
        margins are >= FLOOR (a root at its bound 0 has no slope: IPOPT then crawled, 205 iterations
        instead of 33 on the random 6-joint task at 200 intervals from 0.6 T_m)."""
        k = spline.solve(h0[None], self.W)
        M, q = k.M[0], k.q[0]
        v = np.zeros_like(M)
        v[:, 1:-1] = k.velocity_bounds()[0][0][:, 1:]          # the left-end velocity of every interval
        x = np.zeros(self.nx)
        x[self.ih], x[self.ic] = h0, np.cumsum(h0)
        inside = self.iM >= 0
        x[self.iM[inside]], x[self.iv[inside]] = M[inside], v[inside]
        x[self.iq[:, [1, self.n - 1]]] = q[:, [1, self.n - 1]]
        x[self.ia[inside]] = 0.5 * np.arccos(-np.clip(v / self.V, FLOOR - 1, 1 - FLOOR))[inside]
        return x

    def violation(self, x: np.ndarray, g: np.ndarray) -> float:
        """The NLP's max violation of rows and bounds at (x, g)."""
        return max(float(np.max(np.maximum(self.lbg - g, g - self.ubg), initial=0.0)),
                   float(np.max(np.maximum(self.lbx - x, x - self.ubx), initial=0.0)))


def _roots(theta: np.ndarray, k: int):
    """The margin root of side k, sqrt(1 -/+ v / V), at the angles theta (v = -V cos 2 theta): its value and
    first and second derivatives in theta (sqrt 2 cos theta for the upper limit, sqrt 2 sin theta for the lower)."""
    c, s = np.sqrt(2) * np.cos(theta), np.sqrt(2) * np.sin(theta)
    return (c, -s, -c) if k == 0 else (s, c, -s)


def _flatten(terms, structure: bool):
    """Concatenate (rows, cols, values) terms; the index arrays only when ``structure`` (they are fixed).

    Every term's values are broadcast to its index arrays' shape into one preallocated vector.
    """
    sizes = [np.broadcast(r, c).size for r, c, _ in terms]
    values = np.empty(sum(sizes))
    at = 0
    for (r, c, v), size in zip(terms, sizes):
        values[at:at + size] = np.broadcast_to(v, np.broadcast(r, c).shape).ravel() if np.ndim(v) else v
        at += size
    if not structure:
        return None, None, values
    rows = np.concatenate([np.broadcast_to(r, np.broadcast(r, c).shape).ravel() for r, c, _ in terms])
    cols = np.concatenate([np.broadcast_to(c, np.broadcast(r, c).shape).ravel() for r, c, _ in terms])
    return rows, cols, values


def _callback(name: str, inputs, outputs):
    """A casadi Function computed in numpy on the raw nonzero buffers (no copies).

    inputs: (name, casadi Sparsity) pairs; outputs: (name, Sparsity, function of the inputs) triples, each
    computed only when IPOPT asks for it.
    """
    import casadi as ca

    class Oracle(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.construct(name, {"enable_fd": False})

        def get_n_in(self):
            return len(inputs)

        def get_n_out(self):
            return len(outputs)

        def get_name_in(self, i):
            return inputs[i][0]

        def get_name_out(self, i):
            return outputs[i][0]

        def get_sparsity_in(self, i):
            return inputs[i][1]

        def get_sparsity_out(self, i):
            return outputs[i][1]

        def has_eval_buffer(self):
            return True

        def eval_buffer(self, arg, res):
            ins = [np.zeros(sp.nnz()) if a is None else np.frombuffer(a, dtype=np.float64)
                   for a, (_, sp) in zip(arg, inputs)]
            for r, (_, _, fun) in zip(res, outputs):
                if r is not None:
                    np.frombuffer(r, dtype=np.float64)[:] = fun(*ins)
            return 0

    return Oracle()


def _progress_callback(nx: int, ng: int, say):
    """A CasADi iteration callback: ``say(f, x, g)`` at every IPOPT iteration; a nonzero return stops IPOPT."""
    import casadi as ca

    class Progress(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.construct("progress", {"enable_fd": False})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(nx)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(ng)
            return ca.Sparsity(0, 0)

        def eval(self, arg):
            return [say(float(arg[1]), np.asarray(arg[0]).ravel(), np.asarray(arg[2]).ravel())]

    return Progress()


class Solver:
    """IPOPT on an ``Nlp``, its functions given by numpy callbacks; ``solve(x0)`` -> (x, iterations, status)."""

    def __init__(self, nlp: Nlp, tol: float, max_iter: int, iteration=None):
        import casadi as ca

        nx, ng = nlp.nx, nlp.ng
        X, P = ("x", ca.Sparsity.dense(nx, 1)), ("p", ca.Sparsity.dense(0, 1))
        F, G = ca.Sparsity.dense(1, 1), ca.Sparsity.dense(ng, 1)
        jac = ca.Sparsity(ng, nx, nlp.jac_colind.tolist(), nlp.jac_row.tolist())
        hess = ca.Sparsity(nx, nx, nlp.hess_colind.tolist(), nlp.hess_row.tolist())

        def objective(x, p):
            return nlp.objective(x)

        def constraints(x, p):
            return nlp.constraints(x)
        # Kept on self: casadi holds the callbacks by reference only.
        self.functions = [
            _callback("nlp", [X, P], [("f", F, objective), ("g", G, constraints)]),
            _callback("grad_f", [X, P], [("f", F, objective), ("grad_f_x", X[1], lambda x, p: nlp.gradient(x))]),
            _callback("jac_g", [X, P], [("g", G, constraints), ("jac_g_x", jac, lambda x, p: nlp.jacobian(x))]),
            _callback("hess_lag", [X, P, ("lam_f", F), ("lam_g", G)],
                      [("hess_gamma_x_x", hess, lambda x, p, lf, lg: nlp.hessian(x, float(lf[0]), lg))])]
        # IPOPT scales f down to a largest gradient of 100 by default; at K_T = 0 (jerk only, gradients
        # ~ d^2 / h^2) that stopped 2e-5 (relative) above the optimum on the circle at n = 1000; 1e4: 3e-8.
        # An iterate whose objective has stopped changing (1e-11 relative) for 3 iterations, with the rows
        # and complementarity met to 1e-10 and 1e-9, is taken: at K_T = 1 the multipliers of degenerate
        # active limits converge slowly (random 6x1000: 13 iterations, 3 s, for no change in f).
        # Per iteration (random task, 400 intervals, K_T = 1, 34 iterations): MUMPS's workspace at 50 % over
        # its estimate instead of 1000 % (IPOPT grows it if a factorisation needs more) took 15 to 20 %
        # off, each factorisation no longer touching ten times its memory; no iterative refinement step
        # unless the residual asks for one, another 15 %; each barrier problem solved to 30 mu instead of
        # 10 mu, 2 or 3 iterations fewer, f the same to 1e-7.
        opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": tol,
                "ipopt.max_iter": max_iter, "ipopt.mu_init": 0.1,
                "ipopt.constr_viol_tol": 1e-10, "ipopt.bound_relax_factor": 0.0,
                "ipopt.acceptable_tol": 1e-6, "ipopt.acceptable_iter": 3, "ipopt.acceptable_obj_change_tol": 1e-11,
                "ipopt.acceptable_constr_viol_tol": 1e-10, "ipopt.acceptable_compl_inf_tol": 1e-9,
                "ipopt.mumps_pivot_order": 6, "ipopt.mumps_mem_percent": 50, "ipopt.nlp_scaling_max_gradient": 1e4,
                "ipopt.min_refinement_steps": 0, "ipopt.barrier_tol_factor": 30.0,
                "grad_f": self.functions[1], "jac_g": self.functions[2], "hess_lag": self.functions[3],
                # casadi's own derivatives of the callbacks do not exist: no multipliers recomputed after.
                "no_nlp_grad": True, "calc_lam_x": False, "calc_f": False, "calc_g": False}
        if iteration is not None:
            self.functions.append(_progress_callback(nx, ng, iteration))
            opts["iteration_callback"] = self.functions[-1]
        self.nlp = nlp
        self.solver = ca.nlpsol("largescale", "ipopt", self.functions[0], opts)

    def solve(self, x0: np.ndarray) -> tuple[np.ndarray, int, str]:
        nlp = self.nlp
        sol = self.solver(x0=x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
        st = self.solver.stats()
        return np.array(sol["x"]).ravel(), int(st.get("iter_count", 0)), str(st.get("return_status", "?"))


def pull_inside(problem: TimeJerkProblem, h: np.ndarray) -> tuple[np.ndarray, float]:
    """h scaled by the least c >= 1 (bisection) that makes the exact check pass, if c <= 1 + 1e-5 does."""
    if problem.evaluate(h[None]).max_violation[0] <= 0.0:
        return h, 1.0
    lo, hi = 1.0, min(problem.limits.total_time_s / h.sum(), 1.0 + 1e-5)
    if hi <= 1.0 or problem.evaluate((h * hi)[None]).max_violation[0] > 0.0:
        return h, 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if problem.evaluate((h * mid)[None]).max_violation[0] > 0.0:
            lo = mid
        else:
            hi = mid
    return h * hi, hi


SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def run(problem: TimeJerkProblem, margin: float = 1e-9, tol: float = 1e-7, max_iter: int = 500,
        say=None, h0: np.ndarray | None = None) -> Answer:
    """Solve ``problem`` on the large-scale path; the answer is judged by ``problem.evaluate``.

    IPOPT runs from each of ``starts`` (or from ``h0`` alone) until one run succeeds with an exactly
    feasible answer; else the best answer (strictly feasible first, then the least f) is returned.
    ``say(line)`` gets a progress line every few seconds.

    Examples
    --------
    >>> import alcpso
    >>> env = alcpso.load()
    >>> a = run(alcpso.TimeJerkProblem.from_environment(env, k_t=1.0))
    >>> a.max_violation <= 1e-7, round(a.objective, 4)
    (True, 79.7703)
    """
    check_memory(problem.intervals, problem.joints)
    t0 = time.perf_counter()
    state = {"it": 0, "last": t0}

    def iteration(fval, x, g):
        state["it"] += 1
        now = time.perf_counter()
        if now - state["last"] >= PROGRESS_S:
            say(f"large-scale: iteration {state['it']}, f = {fval:.6g}, max violation {nlp.violation(x, g):.2e} "
                f"(NLP rows), {now - t0:.1f} s")
            state["last"] = now
        return 0

    nlp = Nlp(problem, margin)
    solver = Solver(nlp, tol, max_iter, iteration if say is not None else None)
    t1 = time.perf_counter()
    answers = []
    for start in (starts(problem) if h0 is None else [problem.check_h(h0)[0]]):
        x, iters, status = solver.solve(nlp.x0(start))
        h, c = pull_inside(problem, np.maximum(x[nlp.ih], MIN_H))
        e = problem.evaluate(h[None])
        answers.append((h, float(e.objective[0]), float(e.max_violation[0]), iters, status, c))
        if status in SUCCESS and answers[-1][2] <= STRICT:
            break
    h, f, viol, _, status, c = min(answers, key=lambda a: (a[2] > STRICT, a[1], a[2]))
    return Answer(h, f, viol, t1 - t0, time.perf_counter() - t1, sum(a[3] for a in answers), status, c,
                  len(answers))


def stderr_line(line: str) -> None:
    """The default progress sink: one line on stderr."""
    print(line, file=sys.stderr, flush=True)
