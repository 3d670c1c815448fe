"""The large-scale path of the recommended solver: the simultaneous (sparse) formulation, solved by IPOPT.

Why: dense SLSQP on h alone does O(n^3) work per iteration on a dense Jacobian of about 4 N n rows; with
the knot accelerations as variables every constraint touches one or two intervals, so a sparse
interior-point method does O(n) work per iteration. IPOPT comes with casadi's wheel (MUMPS included;
cyipopt has no wheel), and CasADi gives exact sparse first and second derivatives.

Variables: the n durations h, per joint the interior knot accelerations M_1..M_{n-1} (M_0 = M_n = 0)
and the two virtual knot positions. The spline conditions (velocity continuity at the interior knots,
zero velocity at both ends) are equalities. Every limit of ``problem.evaluate`` is kept exactly, none
sampled:

- acceleration: |M| <= A, bounds; jerk: J h_i -/+ (M_{i+1} - M_i) >= 0, linear rows; sum(h) <= T_m;
- velocity at every knot, rows; the interior extremum of an interval by a *vertex cut*
  -2 s dM (V - s v0) - h M0^2 >= 0 (s = +1 bounds the maximum of a concave interval, -1 the minimum of
  a convex one: with v(s) = v0 + M0 s + dM s^2 / (2 h), the vertex value is v0 - h M0^2 / (2 dM)).
  Cuts are added in rounds where the exact check finds an interior extremum near a limit; each cut's
  sign is a parameter of the one NLP, so the model is never rebuilt.

The limits are shrunk by ``margin`` (relative) in the NLP; the answer is re-judged by
``problem.evaluate`` and, if it is still a hair outside, pulled inside by the time scaling h -> c h.
Memory is O(n): the NLP is sparse (about 60 N nonzeros per interval in its KKT matrix).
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
BYTES_PER_UNIT = 100_000       # peak bytes per interval and joint (casadi + IPOPT + MUMPS): measured 50-100 kB
BASE_BYTES = 200e6             # the interpreter, numpy, casadi
PROGRESS_S = 3.0               # a progress line on stderr every this many seconds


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
    iterations: int
    rounds: int
    cuts: int
    status: str
    scaled: float = 1.0


def start_h(problem: TimeJerkProblem, fill: float) -> np.ndarray:
    """A start shaped like the plan: h_i proportional to the slowest joint's step |dq| / V (the two
    virtual knots split the first and the last step), plus a floor, summing to fill * T_m."""
    W = problem.waypoints
    V = np.asarray(problem.limits.velocity_deg_s, float)[:, None]
    step = (np.abs(np.diff(W, axis=1)) / V).max(axis=0)
    h = np.concatenate([[step[0] / 2, step[0] / 2], step[1:-1], [step[-1] / 2, step[-1] / 2]])
    h = h + 0.1 * h.mean() + 1e-12
    return h * (fill * problem.limits.total_time_s / h.sum())


def default_start(problem: TimeJerkProblem) -> np.ndarray:
    """The plan-shaped start at 0.8 T_m for minimum time (K_T = 1), else the uniform start.

    Measured (circle, 400 intervals): at K_T = 1 the plan's shape takes 183 IPOPT iterations, the uniform
    start 287; at K_T = 0.5 and 0 the uniform start takes 23 and 22 against 57 and 58, and ends lower
    (by 1e-6 relative at K_T = 0: from the plan's shape IPOPT stops at a slightly worse point).
    """
    return start_h(problem, 0.8) if problem.k_t == 1.0 else problem.uniform_start()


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


class Model:
    """The NLP of one task, built once: ``solve(h0, sign)`` runs IPOPT with the vertex cuts of ``sign``."""

    def __init__(self, problem: TimeJerkProblem, margin: float, tol: float, max_iter: int, iteration=None):
        import casadi as ca

        t0 = time.perf_counter()
        self.problem = problem
        W = problem.waypoints
        N, K = W.shape
        n = K + 1
        self.N, self.n = N, n
        lim = problem.limits
        shrink = 1.0 - margin
        V = np.asarray(lim.velocity_deg_s, float) * shrink
        A = np.asarray(lim.acceleration_deg_s2, float) * shrink
        J = np.asarray(lim.jerk_deg_s3, float) * shrink
        kt, kj = problem.k_t, problem.alpha * (1.0 - problem.k_t)

        h = ca.SX.sym("h", 1, n)
        Mi = ca.SX.sym("M", N, n - 1)
        qv = ca.SX.sym("qv", N, 2)
        c = ca.SX.sym("c", 1, n)                                         # c_i = h_0 + ... + h_i
        sig = ca.SX.sym("sigma", N, n)
        x = ca.vertcat(ca.vec(h), ca.vec(Mi), ca.vec(qv), ca.vec(c))
        Z = ca.SX.zeros(N, 1)
        M = ca.horzcat(Z, Mi, Z)                                         # (N, n + 1)
        q = ca.horzcat(ca.DM(W[:, :1]), qv[:, 0], ca.DM(W[:, 1:-1]), qv[:, 1], ca.DM(W[:, -1:]))
        H = ca.repmat(h, N, 1)
        M0, M1 = M[:, :-1], M[:, 1:]
        dM = M1 - M0
        slope = (q[:, 1:] - q[:, :-1]) / H
        v0 = slope - H * (2 * M0 + M1) / 6
        v1 = slope + H * (M0 + 2 * M1) / 6
        f = kt * N * ca.sum2(h) + kj * ca.sum1(ca.sum2(dM * dM / H))
        Vc = ca.repmat(ca.DM(V[:, None]), 1, n)
        Jc = ca.repmat(ca.DM(J[:, None]), 1, n)
        rows = [ca.horzcat(v0[:, :1], v1[:, :-1] - v0[:, 1:], v1[:, -1:]),   # spline conditions = 0
                Jc * H - dM, Jc * H + dM,                                  # jerk >= 0
                c - ca.horzcat(0, c[:, :-1]) - h,                          # = 0; c_{n-1} <= T_m a bound
                v0 / Vc,                                                   # knot velocity in [-1, 1]
                (-2 * sig * dM * (Vc - sig * v0) - H * M0 * M0) / (Vc * Vc)]   # vertex cuts
        g = ca.vertcat(*[ca.vec(r) for r in rows])
        inf = np.inf
        sizes = [N * (n + 1), N * n, N * n, n, N * n, N * n]
        lo = [0.0, 0.0, 0.0, 0.0, -1.0, -inf]
        hi = [0.0, inf, inf, 0.0, 1.0, inf]
        self.lbg = np.concatenate([np.full(s, v) for s, v in zip(sizes, lo)])
        self.ubg = np.concatenate([np.full(s, v) for s, v in zip(sizes, hi)])
        self.cut_rows = sum(sizes[:-1]) + np.arange(N * n).reshape(n, N).T     # (N, n)
        # An inactive cut keeps a finite lower bound that it can never reach (its row is then
        # -h M0^2 / V^2 >= -T_m A^2 / V^2): a free row would leave IPOPT a slack without a barrier.
        self.cut_off = np.repeat(-10.0 * lim.total_time_s * (A / V) ** 2 - 1.0, n).reshape(N, n)
        amax = np.tile(A[:, None], (1, n - 1)).ravel("F")
        T = lim.total_time_s
        self.lbx = np.concatenate([np.full(n, MIN_H), -amax, np.full(2 * N, -inf), np.full(n, 0.0)])
        self.ubx = np.concatenate([np.full(n, T), amax, np.full(2 * N, inf), np.full(n, T)])
        opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": tol,
                "ipopt.acceptable_tol": 1e-7, "ipopt.max_iter": max_iter, "ipopt.mu_init": 0.1,
                "ipopt.constr_viol_tol": 1e-10, "ipopt.bound_relax_factor": 0.0,
                "ipopt.mumps_pivot_order": 6}
        self.iteration = 0
        if iteration is not None:
            self._callback = _progress_callback(x.shape[0], g.shape[0], iteration)
            opts["iteration_callback"] = self._callback
        self.solver = ca.nlpsol("largescale", "ipopt", {"x": x, "f": f, "g": g, "p": ca.vec(sig)}, opts)
        self.build_s = time.perf_counter() - t0

    def x0(self, h0: np.ndarray) -> np.ndarray:
        """The NLP's start at durations h0: the spline of h0 fills the knot accelerations."""
        k = spline.solve(h0[None], self.problem.waypoints)
        return np.concatenate([h0, k.M[0][:, 1:-1].ravel("F"), k.q[0][:, [1, self.n - 1]].ravel("F"),
                               np.cumsum(h0)])

    def lower(self, sign: np.ndarray) -> np.ndarray:
        """The rows' lower bounds with the cuts of ``sign`` on."""
        lbg = self.lbg.copy()
        lbg[self.cut_rows] = np.where(sign != 0, 0.0, self.cut_off)
        return lbg

    def violation(self, x: np.ndarray, g: np.ndarray, sign: np.ndarray) -> float:
        """The NLP's max violation of rows and bounds at (x, g)."""
        return max(float(np.max(np.maximum(self.lower(sign) - g, g - self.ubg), initial=0.0)),
                   float(np.max(np.maximum(self.lbx - x, x - self.ubx), initial=0.0)))

    def solve(self, x0: np.ndarray, sign: np.ndarray) -> tuple[np.ndarray, int, str]:
        """IPOPT from x0 with the cuts of ``sign`` ((N, n) of -1, 0, +1): (x, iterations, status)."""
        lbg = self.lower(sign)
        sol = self.solver(x0=x0, lbx=self.lbx, ubx=self.ubx, lbg=lbg, ubg=self.ubg, p=sign.ravel("F"))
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


def vertex_flags(problem: TimeJerkProblem, h: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, n) masks of the intervals whose interior velocity extremum lies inside the interval and beyond
    (1 - tol) V: a maximum (concave interval) for the first, a minimum (convex) for the second; and the
    sign (+1 concave, -1 convex, 0 none) of the intervals whose extremum lies inside at all."""
    k = spline.solve(h[None], problem.waypoints)
    M, q = k.M[0], k.q[0]
    hh = h[None]
    M0, M1 = M[:, :-1], M[:, 1:]
    dM = M1 - M0
    v0 = (q[:, 1:] - q[:, :-1]) / hh - hh * (2 * M0 + M1) / 6
    inside = M0 * M1 < 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        vstar = np.where(inside, v0 - hh * M0 * M0 / (2 * dM), v0)
    V = np.asarray(problem.limits.velocity_deg_s, float)[:, None] * (1.0 - tol)
    shape = np.where(inside, np.where(dM < 0, 1.0, -1.0), 0.0)
    return inside & (dM < 0) & (vstar > V), inside & (dM > 0) & (vstar < -V), shape


def run(problem: TimeJerkProblem, margin: float = 1e-9, tol: float = 1e-9, max_iter: int = 500,
        max_rounds: int = 6, flag_tol: float = 1e-3, say=None, h0: np.ndarray | None = None) -> Answer:
    """Solve ``problem`` on the large-scale path; the answer is judged by ``problem.evaluate``.

    Rounds: IPOPT with every knot velocity and no interior one; then a cut on every interval whose exact
    interior velocity extremum comes within ``flag_tol`` of its limit, and IPOPT again from the last
    point; until no interval is new. ``say(line)`` gets a progress line every few seconds. ``h0``: the
    start (default: ``default_start``).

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
    n, N = problem.intervals, problem.joints
    state = {"it": 0, "last": t0, "sign": np.zeros((N, n))}
    holder = []

    def iteration(fval, x, g):
        state["it"] += 1
        now = time.perf_counter()
        if now - state["last"] >= PROGRESS_S:
            viol = holder[0].violation(x, g, state["sign"])
            say(f"large-scale: iteration {state['it']}, f = {fval:.6g}, max violation {viol:.2e} "
                f"(NLP rows), {now - t0:.1f} s")
            state["last"] = now
        return 0

    model = Model(problem, margin, tol, max_iter, iteration if say is not None else None)
    holder.append(model)
    t1 = time.perf_counter()
    x = model.x0(default_start(problem) if h0 is None else problem.check_h(h0)[0])
    sign = state["sign"]
    iters = rounds = 0
    while True:
        state["sign"] = sign
        x, it, status = model.solve(x, sign)
        iters += it
        rounds += 1
        h = np.maximum(x[:n], MIN_H)
        if rounds > max_rounds:
            break
        up, down, shape = vertex_flags(problem, h, flag_tol)
        new = (up | down) & (sign == 0)
        # A cut whose interval no longer has its extremum inside, with the cut's convexity, bounds the
        # parabola's vertex outside the interval: it over-restricts (a higher f, or no feasible point
        # at all), so it is dropped and the round is solved again.
        stale = (sign != 0) & (shape != sign)
        if not (new.any() or stale.any()):
            break
        sign = np.where(new, np.where(up, 1.0, -1.0), np.where(stale, 0.0, sign))
    h, c = pull_inside(problem, h)
    e = problem.evaluate(h[None])
    return Answer(h, float(e.objective[0]), float(e.max_violation[0]), t1 - t0, time.perf_counter() - t1,
                  iters, rounds, int((sign != 0).sum()), status, c)


def stderr_line(line: str) -> None:
    """The default progress sink: one line on stderr."""
    print(line, file=sys.stderr, flush=True)
