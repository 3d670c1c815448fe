"""The large-scale path of the recommended solver: the sparse NLP of ``solvers.nlp`` (the spline as
variables, every limit from its family in ``alcpso.task.limits``) solved by IPOPT in one run.

Why: dense SLSQP on h alone does O(n^3) work per iteration on a dense Jacobian of about 4 N n rows; on the
sparse formulation every row touches one interval, so a sparse interior-point method does O(n) work per
iteration. IPOPT comes with casadi's wheel (MUMPS included; cyipopt has no wheel). The derivatives are
written out in numpy and handed to IPOPT through casadi callbacks: CasADi's own symbolic derivatives of
the same kind of NLP took 1 to 3 s to build at 1000 intervals, longer than most solves.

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

import contextlib
import ctypes
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base.memory import check_bytes
from ..base.progress import reporter
from ..schema import MIN_H
from ..task.limits import covered, sampled_peak
from ..task.problem import TimeJerkProblem
from .nlp import Nlp, Unsupported
from .result import STRICT

__all__ = ["Answer", "Nlp", "Unsupported", "available", "check_memory", "run"]

BYTES_PER_UNIT = 30_000        # peak bytes per interval and joint (numpy, IPOPT, MUMPS): measured 17 kB
BASE_BYTES = 200e6             # the interpreter, numpy, casadi
PROGRESS_S = 3.0               # a progress line on stderr every this many seconds
SCREEN_SAMPLES = 2             # torque samples per interval of the first solve of a task with dynamics
ACTIVE = 0.9                   # past this fraction of a sampled limit, the family's own samples are solved
COVERED_TOL = 1e-9             # ... unless the screen's answer holds them all to this (1 - x^2 of each row)
MU_WARM = 1e-3                 # IPOPT's first barrier parameter from the last round's answer


def available() -> bool:
    """Whether casadi (with its bundled IPOPT) can be imported."""
    import importlib.util

    return importlib.util.find_spec("casadi") is not None


def memory_estimate(intervals: int, joints: int) -> float:
    """Bytes the large-scale path needs for a task of this size (linear in intervals x joints)."""
    return BASE_BYTES + BYTES_PER_UNIT * float(intervals) * float(joints)


def check_memory(intervals: int, joints: int) -> None:
    """Refuse, before any work, a task whose estimated memory would not fit (one line)."""
    check_bytes(memory_estimate(intervals, joints),
                f"the task ({intervals} intervals x {joints} joints) on the large-scale solver")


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

    def __init__(self, nlp: Nlp, tol: float, max_iter: int, iteration=None, obj_scale: float = 1.0,
                 mu_init: float = 0.1):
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
                "ipopt.max_iter": max_iter, "ipopt.mu_init": mu_init,
                "ipopt.constr_viol_tol": 1e-10, "ipopt.bound_relax_factor": 0.0,
                "ipopt.acceptable_tol": 1e-6, "ipopt.acceptable_iter": 3, "ipopt.acceptable_obj_change_tol": 1e-11,
                "ipopt.acceptable_constr_viol_tol": 1e-10, "ipopt.acceptable_compl_inf_tol": 1e-9,
                "ipopt.mumps_pivot_order": 6, "ipopt.mumps_mem_percent": 50, "ipopt.nlp_scaling_max_gradient": 1e4,
                "ipopt.min_refinement_steps": 0, "ipopt.barrier_tol_factor": 30.0,
                "ipopt.obj_scaling_factor": obj_scale,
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
        with _one_blas_thread():
            sol = self.solver(x0=x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
        st = self.solver.stats()
        return np.array(sol["x"]).ravel(), int(st.get("iter_count", 0)), str(st.get("return_status", "?"))


@contextlib.contextmanager
def _one_blas_thread():
    """One thread in the OpenBLAS that casadi ships for MUMPS (threadpoolctl does not know its name), for
    the duration of a solve: on 2 cores its threads spun more than they worked (ur5_torque at 200 intervals,
    K_T = 0.5: 5.2 s instead of 7.3 s, most of the difference system time)."""
    import casadi

    try:                                  # the soname MUMPS links to (the wheel's other names are copies)
        lib = ctypes.CDLL(str(Path(casadi.__file__).parent / "libcasadi-tp-openblas.so.0"))
    except OSError:
        lib = None
    if lib is None or not hasattr(lib, "openblas_set_num_threads"):
        yield
        return
    before = lib.openblas_get_num_threads()
    lib.openblas_set_num_threads(1)
    try:
        yield
    finally:
        lib.openblas_set_num_threads(before)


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
    A task with a sampled family (torque) is solved first at ``SCREEN_SAMPLES`` samples per interval;
    where its limit comes within ``ACTIVE`` of binding, or the check finds it outside between the samples,
    it is solved again with the family's own samples (``torques.points``; doubled, up to POINTS, while
    still outside). On the Panda's rectangle (29 intervals, torques at 42 % of their limits) that took
    one solve of 0.4 s instead of 1.2 s; on ur5_torque (binding) one more solve of 0.3 s.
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
    say = reporter(say, __name__)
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

    from ..task.torques import POINTS, points

    full = points(problem.intervals)
    samples, build, solve, answers, iterations, started, before = min(full, SCREEN_SAMPLES), 0.0, 0.0, [], 0, 0, None
    tries = starts(problem) if h0 is None else [problem.check_h(h0)[0]]
    while True:
        t1 = time.perf_counter()
        nlp = Nlp(problem, margin, samples)
        solver = Solver(nlp, tol, max_iter, iteration if say is not None else None, objective_scale(nlp, tries[0]),
                        MU_WARM if before is not None else 0.1)
        t2 = time.perf_counter()
        build += t2 - t1
        state["last"] = t2
        for start in tries:
            x, iters, status = solver.solve(nlp.x0(start))
            h, c = pull_inside(problem, np.maximum(x[nlp.ih], MIN_H))
            e = problem.evaluate(h[None])
            answers.append((h, float(e.objective[0]), float(e.max_violation[0]), iters, status, c, e.g[0]))
            if status in SUCCESS and (answers[-1][2] <= STRICT or outside_only_between(problem, e.g[0], samples, full)):
                break
        solve += time.perf_counter() - t2
        iterations += sum(a[3] for a in answers)
        started += len(answers)
        best = min(answers, key=lambda a: (a[2] > STRICT, a[1], a[2]))
        if best[2] > STRICT and before is not None and before[2] <= STRICT:
            best = before                # the finer samples found nothing inside: the coarser answer stands
        if problem.dynamics is None or samples >= POINTS:
            break
        if best[2] <= STRICT:
            if samples >= full or sampled_peak(problem, best[6]) < ACTIVE or covered(problem, best[0], COVERED_TOL):
                break
            samples = full               # a sampled limit is near: its own samples, so that f is the problem's
        else:                            # outside between the samples: more of them
            samples = full if samples < full else min(POINTS, 2 * samples)
        before, answers = best, []
        tries = [best[0]] + [t for t in tries if t is not best[0]]     # warm: the last answer first
    h, f, viol, _, status, c, _ = best
    return Answer(h, f, viol, build, solve, iterations, status, c, started)


def outside_only_between(problem: TimeJerkProblem, g: np.ndarray, samples: int, full: int) -> bool:
    """Whether a solved answer is outside only in the sampled families, between fewer samples than their
    own: more samples are the remedy, not another start (which on ur5_torque at K_T = 1 found the same
    answer again, in 26 iterations and 0.11 s)."""
    if samples >= full:
        return False
    at, outside = 0, False
    for family in problem.families:
        k = len(family.columns(problem).names)
        if k and (g[at:at + k] > STRICT).any():
            if not family.sampled:
                return False
            outside = True
        at += k
    return outside


def objective_scale(nlp: Nlp, h0: np.ndarray) -> float:
    """IPOPT's objective scaling: 1, or 1 / f(start) where f is below 1 there. IPOPT's tolerances are
    absolute: at K_T = 0 with alpha balanced on a fast arm f is about 1e-6 (ur5_torque), and IPOPT stopped
    0.14 % above the optimum; scaled, f is order 1 at the start. Tasks whose f starts at 1 or more (the
    paper's, every one before alpha = "auto") are solved as they were, bit for bit."""
    f0 = nlp.objective(nlp.x0(h0))
    return 1.0 / f0 if 0.0 < f0 < 1.0 else 1.0
