"""The path within a tolerance: plan points added until the tool stays within ``[path] deviation_mm``.

A user of a welding or gluing robot thinks in a tolerance, not in plan points. ``refine`` starts from
``plan_points`` equally spaced in the path's parameter u, solves, samples the trajectory at 1 kHz
(``alcpso.task.accuracy``) and, in every interval between two plan points where the tool strays more than
the tolerance, inserts plan points equally spaced in u (more where it strays more: the interpolation
error of a smooth joint path falls as the fourth power of the spacing, so an interval e / D over
gets about (e / D)^(1/4) pieces). The new plan points are read from the same IK integration (its steps
do not depend on the times it is read at), and the next solve is warm-started from the previous
trajectory's times, interpolated in u. It stops when the tool is within tolerance, or when
``max_plan_points`` is reached (``met`` False: the caller says where the worst place is).

With ``placement="uniform"`` the same loop keeps the plan points equally spaced (the count grows by
the same rule, applied to the worst interval): the baseline the benchmark compares with.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..base.errors import InputError
from ..base.progress import reporter
from ..task import accuracy, waypoints
from ..task.problem import TimeJerkProblem, balanced_alpha
from ..task.torques import check_static

PLACEMENTS = ("adaptive", "uniform")
# The most pieces one interval is cut into in one round (the error estimate is rough far from the answer).
MAX_SPLIT = 8
# Uniform placement grows the count by at least this factor a round (the baseline: close to its fewest).
UNIFORM_GROWTH = 1.25
# An interval e / D over gets (e / D)^ORDER pieces: the error of a smooth joint path falls as spacing^4.
ORDER = 0.25


@dataclass(frozen=True)
class Round:
    """One solve of the refinement: its plan points, worst deviations, total time and wall time (s)."""

    plan_points: int
    max_mm: float
    orientation_max_deg: float | None
    total_time_s: float
    wall_s: float

    def record(self) -> dict:
        """The round as ``solve --json`` reports it."""
        out = {"plan_points": self.plan_points, "max_deviation_mm": self.max_mm,
               "total_time_s": self.total_time_s, "wall_s": self.wall_s}
        if self.orientation_max_deg is not None:
            out["max_orientation_deviation_deg"] = self.orientation_max_deg
        return out


@dataclass(frozen=True)
class Refinement:
    """The final plan of ``refine``: its problem and result, its deviations, where the plan points are
    (``parameters`` in u, ``plan_times_s`` along the solved trajectory) and every round."""

    met: bool
    env: object
    problem: TimeJerkProblem
    result: object
    deviation: accuracy.Deviation
    orientation: accuracy.OrientationDeviation | None
    parameters: np.ndarray
    plan_times_s: np.ndarray
    rounds: tuple[Round, ...]
    wall_s: float

    @property
    def plan_points(self) -> int:
        """The plan points of the final plan."""
        return int(self.parameters.size)

    def worst(self) -> str:
        """Where the tool strays most: time, plan points, distance (and the orientation, if held)."""
        d = self.deviation
        text = (f"{d.max_mm:.4g} mm from the path at t = {d.t_max_s:.4g} s, between plan points "
                f"{d.between[0]} and {d.between[1]} of {self.plan_points}")
        if self.orientation is not None:
            o = self.orientation
            text += (f"; orientation {o.max_deg:.4g} deg off at t = {o.t_max_s:.4g} s, between plan points "
                     f"{o.between[0]} and {o.between[1]}")
        return text


def _line(r: Round, target: float | None) -> str:
    goal = f" (D = {target:g} mm)" if target is not None else ""
    ori = f", orientation {r.orientation_max_deg:.3g} deg" if r.orientation_max_deg is not None else ""
    return (f"alcpso tolerance: {r.plan_points} plan points, max deviation {r.max_mm:.4g} mm{goal}{ori}, "
            f"total time {r.total_time_s:.4g} s, {r.wall_s:.2f} s")


def interval_excess(trajectory, times, values, limit: float) -> np.ndarray:
    """Per interval between plan points, the worst sampled value over ``limit`` (1: at the limit)."""
    plan_t = accuracy.plan_point_times(trajectory)
    k = np.clip(np.searchsorted(plan_t, times, side="right") - 1, 0, plan_t.size - 2)
    worst = np.zeros(plan_t.size - 1)
    np.maximum.at(worst, k, np.asarray(values) / limit)
    return worst


def check_held(arm, joints: np.ndarray, limit_deg: float, source: str) -> None:
    """The IK's own plan points hold the start orientation only to its accuracy: an
    ``orientation_deviation_deg`` below that cannot be met by adding plan points, so it is refused."""
    q = np.deg2rad(joints.T)
    angle = accuracy.rotation_angle_deg(arm.orientation(q), arm.orientation(q[0]))
    k = int(np.argmax(angle))
    if angle[k] > limit_deg:
        raise InputError(f"{source}: [path] orientation_deviation_deg = {limit_deg:g} cannot be met: the IK's own "
                         f"plan point {k + 1} is already {angle[k]:.3g} deg off the held orientation (raise the "
                         "tolerance above that, or tighten [ik] rtol and atol)")


def pieces(excess: np.ndarray) -> np.ndarray:
    """How many pieces each interval is cut into: (excess)^(1/4), rounded up, at least 2 where over."""
    over = excess > 1.0
    m = np.ones(excess.size, dtype=int)
    m[over] = np.clip(np.ceil(excess[over] ** ORDER * 1.1), 2, MAX_SPLIT).astype(int)
    return m


def split(parameters: np.ndarray, m: np.ndarray, room: int, excess: np.ndarray) -> np.ndarray:
    """``parameters`` with interval i cut into m[i] equal pieces, the worst intervals first while the
    ``room`` (plan points that may still be added) lasts."""
    add = m - 1
    order = np.argsort(-excess, kind="stable")
    keep = np.zeros_like(add)
    left = room
    for i in order:                        # a loop over the intervals that need points, not samples
        if add[i] == 0 or left == 0:
            continue
        keep[i] = min(add[i], left)
        left -= keep[i]
    lo, hi = parameters[:-1], parameters[1:]
    new = [lo[i] + (hi[i] - lo[i]) * np.arange(1, keep[i] + 1) / (keep[i] + 1) for i in np.flatnonzero(keep)]
    return np.sort(np.concatenate([parameters, *new])) if new else parameters


def warm_start(h: np.ndarray, old_u: np.ndarray, new_u: np.ndarray) -> np.ndarray | None:
    """The previous trajectory's intervals carried to new plan parameters: its plan-point times
    interpolated (linearly) in u, the end intervals split by the virtual knot as before."""
    if old_u.size < 3 or new_u.size < 3:
        return None
    knots = np.concatenate([[0.0], np.cumsum(h)])
    plan_t = np.delete(knots, [1, knots.size - 2])
    T = np.interp(new_u, old_u, plan_t)
    dT = np.diff(T)
    r0, r1 = h[0] / (h[0] + h[1]), h[-2] / (h[-2] + h[-1])
    return np.concatenate([[dT[0] * r0, dT[0] * (1 - r0)], dT[1:-1], [dT[-1] * r1, dT[-1] * (1 - r1)]])


def refine(env, *, k_t: float | None = None, alpha: float | None = None, method: str | None = None,
           seed: int | None = None, placement: str = "adaptive", rate_hz: float = accuracy.DEFAULT_RATE_HZ,
           progress=None) -> Refinement:
    """Solve with plan points added until the tool is within ``[path] deviation_mm`` (and the tool's
    orientation within ``orientation_deviation_deg``, if given) or ``max_plan_points`` is reached.

    Parameters
    ----------
    env : alcpso.schema.Environment
        With [robot], [path] (``deviation_mm`` or ``orientation_deviation_deg`` set) and
        ``[waypoints] source = "ik"``.
    k_t, alpha : float, optional
        As ``TimeJerkProblem.from_environment``.
    method, seed : optional
        As ``alcpso.solvers.solve``; "recommended" and "sqp" are warm-started.
    placement : str
        ``"adaptive"`` (where the tool strays) or ``"uniform"`` (equally spaced, the baseline).
    rate_hz : float
        Sampling rate of the deviation, Hz.
    progress : callable(str), optional
        Told a line after every round (default: this module's logger, ``base.progress``).

    Returns
    -------
    Refinement
        ``met`` False when the budget ran out first.

    Examples
    --------
    >>> from alcpso.task import environment, problems
    >>> env = environment.with_deviation(problems.task("circle_13"), 5.0)
    >>> r = refine(env, k_t=0.5, progress=None)
    >>> r.met, r.deviation.max_mm <= 5.0, r.plan_points >= 13
    (True, True, True)
    """
    from . import solve

    say = reporter(progress, __name__)
    t0 = time.perf_counter()
    path = env.path
    D, A = path.deviation_mm, path.orientation_deviation_deg
    if D is None and A is None:
        raise InputError(f"{env.source}: refine needs [path] deviation_mm or orientation_deviation_deg")
    if placement not in PLACEMENTS:
        raise InputError(f"placement must be one of {', '.join(PLACEMENTS)}, got {placement!r}")
    budget = path.max_plan_points
    arm, curve = waypoints.task_of(env)
    total_u = float(curve.travelled(curve.duration))
    u = np.linspace(0.0, total_u, path.plan_points)
    pose = env.ik.task == "pose"
    k_t = env.objective.k_t[0] if k_t is None else k_t
    warm = (method or "recommended") in ("recommended", "sqp")
    rounds, x0, last_u = [], None, None
    read = waypoints.path_reader(env)                       # one integration, read at more times each round
    if alpha is None:               # one alpha for every round: "auto" is balanced on the first plan points
        alpha = env.objective.alpha if env.objective.alpha is not None else balanced_alpha(read(u), env.limits)
    mark = t0                                        # a round's wall time includes what came before it
    while True:
        joints = read(u)
        if A is not None:
            check_held(arm, joints, A, env.source)     # a floor no plan point can lower: stop at once
        prob = TimeJerkProblem.from_environment(env, k_t=k_t, alpha=alpha, waypoints=joints)
        check_static(prob)               # a hold no timing meets: stop now, not after every round
        if x0 is not None:
            x0 = np.clip(x0, 1e-3 * x0.mean(), None)
        result = solve(prob, method, env, seed=seed, x0=x0 if warm else None)
        traj = prob.trajectory(result.h)
        dev = accuracy.path_deviation(traj, arm, curve, parameters=u, rate_hz=rate_hz)
        ori = accuracy.orientation_deviation(traj, arm, joints[:, 0], rate_hz=rate_hz) if pose else None
        excess = np.zeros(u.size - 1)
        if D is not None:
            sampled = interval_excess(traj, dev.times, dev.distance_mm, D)
            excess = np.maximum(excess, np.maximum(sampled, dev.gap_mm / D))      # a skipped stretch too
        if A is not None:
            excess = np.maximum(excess, interval_excess(traj, ori.times, ori.angle_deg, A))
        now = time.perf_counter()
        rounds.append(Round(u.size, dev.max_mm, None if ori is None else ori.max_deg, result.total_time, now - mark))
        mark = now
        say(_line(rounds[-1], D))
        met = bool(excess.max() <= 1.0)
        if met or u.size >= budget:
            return Refinement(met, env.with_plan_points(u.size), prob, result, dev,
                              ori, u, accuracy.plan_point_times(traj), tuple(rounds), time.perf_counter() - t0)
        last_u = u
        if placement == "adaptive":
            u = split(u, pieces(excess), budget - u.size, excess)
        else:
            grow = max(UNIFORM_GROWTH, min(MAX_SPLIT, 1.1 * float(excess.max()) ** ORDER))
            count = min(budget, max(u.size + 1, math.ceil((u.size - 1) * grow) + 1))
            u = np.linspace(0.0, total_u, count)
        x0 = warm_start(result.h, last_u, u)
