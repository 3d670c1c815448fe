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

import time
from dataclasses import dataclass

import numpy as np

from ..base.memory import check_bytes
from ..base.progress import reporter
from ..schema import MIN_H
from ..task.limits import covered, sampled_peak
from ..task.problem import TimeJerkProblem
from . import ipopt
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
        with ipopt.solver(nlp, tol, max_iter, iteration if say is not None else None,
                          objective_scale(nlp, tries[0]), MU_WARM if before is not None else 0.1) as solver:
            t2 = time.perf_counter()
            build += t2 - t1
            state["last"] = t2
            for start in tries:
                x, iters, status = solver.solve(nlp.x0(start))
                h, c = pull_inside(problem, np.maximum(x[nlp.ih], MIN_H))
                e = problem.evaluate(h[None])
                answers.append((h, float(e.objective[0]), float(e.max_violation[0]), iters, status, c, e.g[0]))
                if status in ipopt.SUCCESS and (answers[-1][2] <= STRICT
                                                or outside_only_between(problem, e.g[0], samples, full)):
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
