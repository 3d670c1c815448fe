"""The task and its inverse kinematics: a path with a trapezoidal time law, tracked by
damped-least-squares configuration control (paper §4, eq. 11), integrated in time.

The plan points of the trajectory optimisation are the joint angles where the tip passes equally
spaced points of the path (central angles of a circle, arc lengths of a line or a polyline). The
paper took them from integrating eq. (11), so they carry the integration's drift (its last point is
not its first); `plan_points` reproduces that, or returns the paper's Table 1 itself when the
environment says so. Any arm of `alcpso.models.robot` and any path of `alcpso.models.paths` go through the same
code: the task is the tip position (2 or 3 rows) plus the paper's additional task row, or plus the
start orientation held (``[ik] task = "pose"``).
"""

from __future__ import annotations

import logging
import time

import numpy as np

from .. import schema
from ..base.errors import InputError

_SAME_AGAIN_S = 30.0          # a progress line that repeats the last percentage waits this long
_PROGRESS_AFTER_S = 2.0       # a run longer than this reports its progress on stderr, every 2 s
RANGE_BUFFER = 0.1            # the fraction of a joint range, at each end, where the null space pushes back
RANGE_SLACK_RAD = 1e-9        # rounding of a range's bound


class _GiveUp(Exception):
    pass


def _where(path, t: float) -> str:
    """'t = 3.2 s, 41% of the path, between plan points 3 and 4' for messages."""
    plan = path.plan_times()
    k = int(np.clip(np.searchsorted(plan, t, side="right"), 1, plan.size - 1))
    frac = float(path.travelled(t)) / float(path.travelled(path.duration))
    return f"t = {t:.4g} s, {100 * frac:.0f}% of the path, between plan points {k} and {k + 1}"


def _orientation_error(R_d, R) -> np.ndarray:
    """Planar: the angle difference; in space: ½ Σ r_i × r_d,i = ½ vee(M − Mᵀ), M = R_d Rᵀ (the
    small-angle rotation vector of R_d Rᵀ, in the base frame, what the angular Jacobian's rows measure)."""
    if R.shape == (1,):
        return R_d - R
    M = R_d @ R.T
    return 0.5 * np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])


def _tasks(arm, settings: schema.IKSettings, q0: np.ndarray):
    """The rows beyond the tip position, as (jacobian, error) of (q, R, angular Jacobian), or None."""
    if settings.task == "pose":
        R_d = arm.orientation(q0)
        return (lambda q, Ja: Ja), (lambda q, R: _orientation_error(R_d, R))
    row = np.asarray(settings.additional_task, dtype=float)
    if row.size == 0:
        return None
    phi_d = row @ q0
    return (lambda q, Ja: row), (lambda q, R: [phi_d - row @ q])


def check_reach(arm, q0: np.ndarray, path) -> None:
    """A path point farther from the arm's first joint than the arm can stretch is an InputError
    naming the nearest plan point and how far out it is.

    Parameters
    ----------
    arm : PlanarArm, DHArm or URDFArm
    q0 : numpy.ndarray (L,)
        Start configuration in radians (where the first joint is).
    path : a path of ``alcpso.models.paths``

    Examples
    --------
    >>> from alcpso.task import environment, ik, waypoints
    >>> arm, path = waypoints.task_of(environment.load())
    >>> ik.check_reach(arm, np.zeros(3), path)      # the paper's circle is within 4590 mm
    """
    base = arm.joint_positions(q0)[0]
    reach = arm.reach_mm
    plan = path.plan_positions()
    out = np.linalg.norm(plan - base, axis=-1) - reach
    if out.max() > 0:
        k = int(np.argmax(out))
        raise InputError(f"[path] plan point {k + 1} at ({', '.join(f'{v:.1f}' for v in plan[k])}) mm is "
                         f"{out[k]:.1f} mm beyond the arm's reach ({reach:.1f} mm from its first joint)")
    t = np.linspace(0.0, path.duration, 2001)
    out = np.linalg.norm(path.position(t) - base, axis=-1) - reach
    if out.max() > 0:
        k = int(np.argmax(out))
        raise InputError(f"[path] the path leaves the arm's reach by {out[k]:.1f} mm at {_where(path, t[k])}")


def bring_to_start(arm, q0: np.ndarray, target: np.ndarray, settings: schema.IKSettings,
                   iterations: int = 200) -> np.ndarray:
    """Iterated damped least squares from q0 (radians) until the tip is on ``target`` (to 1e-9 mm),
    the nearest such configuration in the sense of the joint weights.

    Parameters
    ----------
    arm : PlanarArm, DHArm or URDFArm
    q0 : numpy.ndarray (L,), radians
    target : numpy.ndarray (dimension,), mm
    settings : alcpso.schema.IKSettings
        ``damping`` and ``joint_weights`` are used.
    iterations : int
        At most this many steps, then an InputError saying how far the tip stayed.

    Returns
    -------
    numpy.ndarray (L,), radians

    Examples
    --------
    >>> from alcpso.task import environment, ik, waypoints
    >>> env = environment.load()
    >>> arm, _ = waypoints.task_of(env)
    >>> q = ik.bring_to_start(arm, np.deg2rad(env.robot.start_deg), np.array([4000.0, 0.0]), env.ik)
    >>> bool(np.linalg.norm(arm.forward(q) - [4000.0, 0.0]) < 1e-9)
    True
    """
    wv_inv = 1.0 / np.asarray(settings.joint_weights, dtype=float)
    q = q0.copy()
    lam2 = settings.damping ** 2
    for _ in range(iterations):
        e = target - arm.forward(q)
        if np.linalg.norm(e) < 1e-9:
            return q
        J = arm.jacobian(q)
        JW = J * wv_inv
        q = q + JW.T @ np.linalg.solve(JW @ J.T + lam2 * np.eye(J.shape[0]), e)
    miss = float(np.linalg.norm(target - arm.forward(q)))
    raise InputError(f"[robot] start_deg cannot be brought onto the path's start "
                     f"({', '.join(f'{v:.1f}' for v in target)}) mm: damped least squares stays {miss:.3g} mm "
                     "away (out of reach, or a singular start)")


def solve_ik(arm, q0_deg, path, settings: schema.IKSettings, times, *, progress=None, ranges=None) -> np.ndarray:
    """Joint angles (len(times), L) in degrees along the path, from eq. (11) integrated from q0
    (``ik_reader`` up to the last time, read at ``times``).

    Examples
    --------
    >>> from alcpso.models import robot, paths
    >>> from alcpso.task import environment
    >>> from alcpso.task.ik import solve_ik
    >>> env = environment.load()
    >>> p = paths.from_environment(env.path)
    >>> solve_ik(robot.from_environment(env.robot), env.robot.start_deg, p, env.ik, p.plan_times()).shape
    (7, 3)
    """
    times = np.asarray(times, dtype=float)
    if times.ndim != 1:
        raise ValueError(f"times must be one-dimensional, got shape {times.shape}")
    if times.size and (not np.all(np.isfinite(times)) or times.min() < 0):
        raise ValueError("times must be finite and >= 0")
    return ik_reader(arm, q0_deg, path, settings, times, progress=progress, ranges=ranges)(times)


def _range_push(ranges_deg, L: int):
    """The null-space velocity (rad/s per unit of [ik] range_gain) that keeps a redundant arm inside its
    joint ranges: zero in the middle, growing quadratically through the last RANGE_BUFFER of each range to
    one at its bound; or None without a finite range."""
    if ranges_deg is None:
        return None
    r = np.deg2rad(np.asarray(ranges_deg, dtype=float).reshape(L, 2))
    both = np.isfinite(r).all(axis=1)
    if not both.any():
        return None
    lo, hi = np.where(both, r[:, 0], -np.inf), np.where(both, r[:, 1], np.inf)
    buffer = np.where(both, RANGE_BUFFER * (hi - lo), 1.0)

    def push(q: np.ndarray) -> np.ndarray:
        up = np.maximum(q - (hi - buffer), 0.0) / buffer
        down = np.maximum((lo + buffer) - q, 0.0) / buffer
        return down * down - up * up

    return push


def ik_reader(arm, q0_deg, path, settings: schema.IKSettings, times, *, progress=None, ranges=None):
    """Eq. (11) integrated from q0 up to the last of ``times``, once: a function of times (within
    that span) giving the joints (len(at), L) in degrees, read from the integration's dense output.
    The steps do not depend on the times read, so reading more times (a refinement's new plan
    points) costs no new integration and leaves the others' values as they were.

    q̇ = W_v⁻¹ Jᵀ (J W_v⁻¹ Jᵀ + λ² W⁻¹)⁻¹ (Ẋ_d + K e), with J = [tip Jacobian (mm/rad); task rows]
    and e = [x_d − x; task error]. The task rows are the additional task Φ = row·q held at its value
    at q0 (``task = "position"``), or the orientation held at q0 (``task = "pose"``). The state is in
    radians, the task in mm and radians, as the paper's MATLAB would have it; the damping λ²
    therefore barely touches the position rows (J Jᵀ ~ 10⁷ mm²) but weighs on the additional task,
    which is why Φ drifts and the last plan point differs from the first.

    When the tip at q0 misses the path's start by more than ``settings.tolerance_mm``, q0 is first
    brought onto it by iterated damped least squares. Along the way the tip may never be farther than
    ``tolerance_mm`` from the desired point (checked at every integration step and every requested
    time) and the integration may spend at most ``max_evaluations`` right-hand sides: either failure
    is an InputError saying where on the path. ``progress(fraction)`` is called during long runs
    (default: a line on stderr every 2 s once a run takes longer than 2 s).

    ``ranges`` (L, 2), degrees (lower, upper; +-inf for none): the joint ranges. A redundant arm (more
    joints than task rows) is kept inside them by a velocity in the null space of its task, zero in the
    middle of each range and ``[ik] range_gain`` rad/s at its bound (the damped pseudo-inverse J#:
    q̇ = J#(ẋ + K e) + (I - J# J) z). A joint that leaves its range anyway is an InputError naming the
    joint, the place on the path and the range.

    Parameters
    ----------
    arm : PlanarArm, DHArm or URDFArm
    q0_deg : array_like (L,)
        Start configuration, degrees.
    path : a path of ``alcpso.models.paths`` (CirclePath, SpaceCircle, Polyline)
    settings : alcpso.schema.IKSettings
    times : array_like
        Times (s) to integrate up to (the largest) and to check the tip at.

    Returns
    -------
    callable(at) -> numpy.ndarray (len(at), L), degrees

    Examples
    --------
    >>> from alcpso.models import robot, paths
    >>> from alcpso.task import environment
    >>> env = environment.load()
    >>> p = paths.from_environment(env.path)
    >>> read = ik_reader(robot.from_environment(env.robot), env.robot.start_deg, p, env.ik, [p.duration])
    >>> bool(np.allclose(read(p.plan_times()), solve_ik(robot.from_environment(env.robot), env.robot.start_deg,
    ...                                                  p, env.ik, p.plan_times())))
    True
    """
    q0 = np.deg2rad(np.asarray(q0_deg, dtype=float))
    times = np.asarray(times, dtype=float)
    L = arm.joints
    if q0.shape != (L,):
        raise ValueError(f"q0_deg needs {L} values, got shape {q0.shape}")
    if times.ndim != 1:
        raise ValueError(f"times must be one-dimensional, got shape {times.shape}")
    if times.size and (not np.all(np.isfinite(times)) or times.min() < 0):
        raise ValueError("times must be finite and >= 0")
    if getattr(path, "dimension", arm.dimension) != arm.dimension:
        raise ValueError(f"the path is in {path.dimension}D, the arm's tip in {arm.dimension}D")
    extra = _tasks(arm, settings, q0)
    Ja0 = arm.kinematics(q0)[3]
    rows = arm.dimension + (0 if extra is None else np.atleast_2d(extra[0](q0, Ja0)).shape[0])
    if len(settings.joint_weights) != L or len(settings.task_weights) != rows:
        raise ValueError(f"IK settings do not fit a {L}-joint arm with {rows} task rows: joint_weights "
                         f"need {L} values, task_weights {rows}")
    check_reach(arm, q0, path)
    tol = settings.tolerance_mm
    start = path.position(0.0)
    miss = float(np.linalg.norm(arm.forward(q0) - start))
    if miss > tol:
        given = q0
        q0 = bring_to_start(arm, q0, start, settings)
        extra = _tasks(arm, settings, q0)
        logging.getLogger(__name__).warning(
            f"alcpso ik: [robot] start_deg puts the tip {miss:.3g} mm from the path's start; the plan starts where "
            f"damped least squares brought the arm (up to {np.rad2deg(np.abs(q0 - given)).max():.3g} deg away): "
            "the approach from start_deg is not part of the plan")

    wv_inv = 1.0 / np.asarray(settings.joint_weights, dtype=float)        # W_v⁻¹ (diagonal)
    w_inv = np.diag(1.0 / np.asarray(settings.task_weights, dtype=float))  # W⁻¹
    damp = settings.damping ** 2 * w_inv
    gain = settings.gain
    budget = settings.max_evaluations
    clock = {"evals": 0, "start": time.monotonic(), "shown": None}
    if progress is None:
        def progress(fraction: float) -> None:
            logging.getLogger(__name__).info(f"alcpso ik: {100 * fraction:.0f}% of the path")

    def tick(t: float) -> None:
        clock["evals"] += 1
        if clock["evals"] > budget:
            raise _GiveUp(t)
        if clock["evals"] % 256 == 0:
            now = time.monotonic()
            last = clock["shown"] if clock["shown"] is not None else clock["start"]
            if now - clock["start"] > _PROGRESS_AFTER_S and now - last >= _PROGRESS_AFTER_S:
                fraction = float(path.travelled(t)) / float(path.travelled(path.duration))
                # the same percentage again says nothing new: shown once, then only every _SAME_AGAIN_S
                if round(100 * fraction) != clock.get("pct") or now - last >= _SAME_AGAIN_S:
                    clock["shown"], clock["pct"] = now, round(100 * fraction)
                    progress(fraction)

    push = _range_push(ranges, L) if L > rows and settings.range_gain > 0 else None
    if push is not None:
        task_jac, task_err = extra if extra is not None else ((lambda q, Ja: np.empty((0, L))), (lambda q, R: []))
        zeros = np.zeros(rows - arm.dimension)
        kr = settings.range_gain

        def rhs(t: float, q: np.ndarray) -> np.ndarray:
            tick(t)
            x, R, Jp, Ja = arm.kinematics(q)
            x_d, v_d = path.target(t)
            J = np.vstack([Jp, task_jac(q, Ja)])
            e = np.concatenate([x_d - x, task_err(q, R)])
            z = kr * push(q)                                               # null-space velocity, rad/s
            JWv = J * wv_inv
            y = np.linalg.solve(JWv @ J.T + damp, np.concatenate([v_d, zeros]) + gain * e - J @ z)
            return JWv.T @ y + z                                           # J#(b - J z) + z
    elif extra is None:
        def rhs(t: float, q: np.ndarray) -> np.ndarray:
            tick(t)
            x, _, J, _ = arm.kinematics(q)
            x_d, v_d = path.target(t)
            JWv = J * wv_inv
            y = np.linalg.solve(JWv @ J.T + damp, v_d + gain * (x_d - x))
            return JWv.T @ y
    else:
        task_jac, task_err = extra
        zeros = np.zeros(rows - arm.dimension)

        def rhs(t: float, q: np.ndarray) -> np.ndarray:
            tick(t)
            x, R, Jp, Ja = arm.kinematics(q)                               # one pass of the arm's model
            x_d, v_d = path.target(t)
            J = np.vstack([Jp, task_jac(q, Ja)])                           # (rows, L)
            e = np.concatenate([x_d - x, task_err(q, R)])
            xdot = np.concatenate([v_d, zeros])
            JWv = J * wv_inv                                               # J W_v⁻¹
            y = np.linalg.solve(JWv @ J.T + damp, xdot + gain * e)
            return JWv.T @ y                                               # W_v⁻¹ Jᵀ y

    bounds = None if ranges is None else np.deg2rad(np.asarray(ranges, dtype=float).reshape(L, 2))
    names = getattr(arm, "joint_names", None) or tuple(f"q{j + 1}" for j in range(L))

    def check(t: np.ndarray, q: np.ndarray) -> None:
        if bounds is not None and q.size:
            over = np.maximum(q - bounds[:, 1], bounds[:, 0] - q)            # (steps, L), > 0 outside
            k, j = np.unravel_index(int(np.argmax(over)), over.shape)
            if over[k, j] > RANGE_SLACK_RAD:
                lo, hi = np.rad2deg(bounds[j])
                raise InputError(f"the IK drives joint {names[j]!r} to {np.rad2deg(q[k, j]):.4g} deg at "
                                 f"{_where(path, float(t[k]))}, outside its range [{lo:.4g}, {hi:.4g}] deg "
                                 f"([limits] position_deg){' even with the null space pushing back' if push else ''}: "
                                 "the path is out of the arm's ranges from this start_deg")
        err = np.linalg.norm(arm.forward(q) - path.position(t), axis=-1)
        if err.size and err.max() > tol:
            k = int(np.argmax(err))
            raise InputError(f"the IK cannot follow the path: the tip is {err[k]:.3g} mm from the desired point "
                             f"at {_where(path, float(t[k]))}, above [ik] tolerance_mm = {tol:g} (a singularity, "
                             "a point out of reach, or a path too fast for gain and damping)")

    from .ode import dop853  # scipy.integrate's DOP853 as solve_ivp runs it, without its 0.45 s import

    order = np.argsort(times, kind="stable")
    sorted_t = times[order]
    t_end = sorted_t[-1] if times.size else 0.0
    # Integrate segment by segment between the path's breakpoints, so that no step straddles a jump
    # in the desired acceleration; each segment's end state starts the next.
    edges = sorted({0.0, t_end, *(b for b in path.breakpoints() if 0.0 < b < t_end)})
    pieces = []
    q = q0
    for lo, hi in zip(edges[:-1], edges[1:]):
        try:
            sol = dop853(rhs, lo, hi, q, settings.rtol, settings.atol)
        except _GiveUp as e:
            raise InputError(f"the IK gave up after [ik] max_evaluations = {budget} right-hand sides at "
                             f"{_where(path, float(e.args[0]))}: the path is too long or too hard to follow "
                             "(a singularity?); shorten it or raise max_evaluations") from None
        if not sol.success:
            raise InputError(f"the IK integration failed at {_where(path, float(lo))}: {sol.message}")
        check(sol.t, sol.y.T)
        pieces.append((hi, sol.sol))
        q = sol.y[:, -1]

    def read(at) -> np.ndarray:
        """Joints (len(at), L) in degrees at times ``at`` (within what was integrated), checked."""
        at = np.asarray(at, dtype=float)
        if at.size and (not np.all(np.isfinite(at)) or at.min() < 0 or at.max() > t_end):
            raise ValueError(f"times must lie in [0, {t_end:g}] s, what was integrated")
        out = np.empty((at.size, L))
        order = np.argsort(at, kind="stable")
        sorted_t = at[order]
        done = 0
        if at.size and sorted_t[0] == 0.0:
            n0 = int(np.searchsorted(sorted_t, 0.0, side="right"))
            out[order[:n0]] = q0
            done = n0
        for hi, dense in pieces:
            upto = int(np.searchsorted(sorted_t, hi, side="right"))
            if upto > done:
                out[order[done:upto]] = dense(sorted_t[done:upto]).T
                check(sorted_t[done:upto], out[order[done:upto]])
                done = upto
        return np.rad2deg(out)

    return read
