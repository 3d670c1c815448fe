"""How far the tool strays from its path between the plan points.

The trajectory optimisation sees only the plan points: between them the joint-space spline carries
the tip wherever the joints' cubic interpolation puts it. Sampling the solved trajectory densely in
time, running the forward kinematics and measuring each tip's distance from the desired curve (the
shortest distance to the curve, not to the point the time law would have reached) gives the number a
user of a real arm needs: the worst and the RMS deviation, and where the worst one happens.

The distance to the curve as a set cannot see a stretch the tool skipped (a path that runs out and
back along one line: the tool may turn back before the corner and stay on the path). So each interval
between two plan points is also measured the other way: every point of the path's own stretch between
those plan points (by the path's parameter u, corners included) must lie near what the tool traced in
that interval. The worst of both ways, per interval, is ``gap_mm``; ``max_mm`` is the worst of all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models import paths, robot

DEFAULT_RATE_HZ = 1000.0


@dataclass(frozen=True)
class Deviation:
    """The tip's distance from the desired path along a trajectory sampled at ``rate_hz``.

    ``rms_mm`` is the root mean square over the equally spaced samples (a time average); ``t_max_s``,
    ``tip_max_mm`` and ``between`` say where the worst sample is: its time, the tip there, and the
    plan points (1-based) it lies between. ``gap_mm`` is, per interval between plan points, how far
    the tool's trace and the path's stretch between those plan points are apart (both ways); None
    when the plan points' places on the path are not known.
    """

    max_mm: float
    rms_mm: float
    t_max_s: float
    tip_max_mm: tuple[float, ...]
    between: tuple[int, int]
    rate_hz: float
    times: np.ndarray        # (T,) s
    distance_mm: np.ndarray  # (T,)
    tip_mm: np.ndarray       # (T, dimension)
    gap_mm: np.ndarray | None  # (plan points - 1,)

    def summary(self) -> dict[str, float]:
        """What ``alcpso solve --json`` reports as ``path_deviation_mm``."""
        return {"max": self.max_mm, "rms": self.rms_mm}


def plan_point_times(trajectory) -> np.ndarray:
    """The times the trajectory passes its plan points: every knot but the two virtual ones.

    Parameters
    ----------
    trajectory : alcpso.models.trajectory.Trajectory

    Returns
    -------
    numpy.ndarray (plan points,), s

    Examples
    --------
    >>> from alcpso.task import environment, problem
    >>> prob = problem.TimeJerkProblem.from_environment(environment.load())
    >>> plan_point_times(prob.trajectory(prob.uniform_start())).tolist()
    [0.0, 15.0, 22.5, 30.0, 37.5, 45.0, 60.0]
    """
    t = np.asarray(trajectory.knot_times)
    keep = np.ones(t.size, dtype=bool)
    keep[[1, t.size - 2]] = False
    return t[keep]


def path_deviation(trajectory, arm, path, *, parameters=None, rate_hz: float = DEFAULT_RATE_HZ) -> Deviation:
    """Sample ``trajectory`` at ``rate_hz`` and measure the tip's distance from ``path``.

    Parameters
    ----------
    trajectory : alcpso.models.trajectory.Trajectory
        Joint positions in degrees.
    arm : PlanarArm, DHArm or URDFArm
        Any model of ``alcpso.models.robot`` (its ``forward`` takes radians, gives mm).
    path : a path of ``alcpso.models.paths``
    parameters : array_like (plan points,), optional
        The path parameter u of each plan point (the IK's: ``path.plan_parameters()``, or a
        refinement's); without it their places on the path are not known, and only the distance to
        the path as a set is measured (``gap_mm`` None).
    rate_hz : float
        Samples per second (the end of the trajectory is always included).

    Returns
    -------
    Deviation

    Examples
    --------
    >>> import numpy as np
    >>> from alcpso.models import robot, paths
    >>> from alcpso.task import accuracy, environment, problem
    >>> env = environment.load()
    >>> prob = problem.TimeJerkProblem.from_environment(env)
    >>> traj = prob.trajectory(prob.uniform_start())
    >>> d = accuracy.path_deviation(traj, robot.from_environment(env.robot), paths.from_environment(env.path))
    >>> d.max_mm > d.rms_mm > 0
    True
    """
    times, samples = trajectory.sample(rate_hz)
    tip = arm.forward(np.deg2rad(samples["position"]))
    dist = np.asarray(path.distance(tip), dtype=float)
    plan_t = plan_point_times(trajectory)
    gap = None
    if parameters is not None:
        u = np.asarray(parameters, dtype=float)
        if u.shape != plan_t.shape:
            raise ValueError(f"parameters has {u.size} values for {plan_t.size} plan points")
        ends = arm.forward(np.deg2rad(trajectory(plan_t)))           # the tip at the plan points themselves
        gap = stretch_gaps(path, u, times, tip, plan_t, ends)
    k = int(np.argmax(dist))
    seg = int(np.clip(np.searchsorted(plan_t, times[k], side="right"), 1, plan_t.size - 1))
    worst = float(dist[k])
    if gap is not None and gap.max() > worst:   # a stretch skipped or cut: the worst sample there
        seg = int(np.argmax(gap)) + 1
        worst = float(gap[seg - 1])
        inside = np.flatnonzero((times >= plan_t[seg - 1]) & (times <= plan_t[seg]))
        k = int(inside[np.argmax(dist[inside])]) if inside.size else k
    return Deviation(max_mm=worst, rms_mm=float(np.sqrt(np.mean(dist ** 2))), t_max_s=float(times[k]),
                     tip_max_mm=tuple(float(v) for v in tip[k]), between=(seg, seg + 1), rate_hz=float(rate_hz),
                     times=times, distance_mm=dist, tip_mm=tip, gap_mm=gap)


def stretch_gaps(path, u, times, tip, plan_t, ends) -> np.ndarray:
    """Per interval between plan points, the two-way distance (Hausdorff) between the tool's trace
    and the path's stretch from u[i] to u[i + 1], both as polylines: the trace's samples between the
    tips at the two plan points (``ends``), and the stretch sampled as finely (corners included).
    Each distance is to the nearest vertex's two edges: never less than the true one."""
    gaps = np.zeros(u.size - 1)
    k = np.searchsorted(times, plan_t, side="right")        # the first sample after each plan point
    corners = path.corners()
    for i in range(u.size - 1):                     # a loop over intervals, each vectorised
        inner = tip[k[i]:k[i + 1]]
        inner = inner[times[k[i]:k[i + 1]] < plan_t[i + 1]]
        trace = np.concatenate([ends[i:i + 1], inner, ends[i + 1:i + 2]])
        count = max(32, trace.shape[0])
        s = np.union1d(np.linspace(u[i], u[i + 1], count), corners[(corners > u[i]) & (corners < u[i + 1])])
        stretch = path.point(s)
        gaps[i] = max(_to_polyline(stretch, trace).max(), _to_polyline(trace, stretch).max())
    return gaps


BRUTE_PAIRS = 4_000_000  # point-vertex pairs up to which the nearest vertex is found without a k-d tree
CHUNK_PAIRS = 500_000    # ... that many at a time (8 bytes each)


def _nearest(points: np.ndarray, vertices: np.ndarray):
    """Each point's distance to its nearest vertex and that vertex's index.

    Up to BRUTE_PAIRS pairs (a fast plan's interval at 1 kHz: a few hundred samples each) the nearest
    vertex is the least of |v|^2 - 2 p.v over all vertices, one matrix product per chunk, and its
    distance is then computed directly; beyond, scipy's k-d tree, whose import (scipy.spatial and
    scipy.sparse, 0.27 s) a fast plan's ``alcpso solve`` thus skips. The same vertex and distance as
    the tree's (tests/test_ode.py), but where two vertices tie to rounding, either is nearest."""
    P, V = points.shape[0], vertices.shape[0]
    if P * V > BRUTE_PAIRS:
        from scipy.spatial import cKDTree

        return cKDTree(vertices).query(points)
    j = np.empty(P, dtype=np.intp)
    vv = (vertices * vertices).sum(-1)
    step = max(1, CHUNK_PAIRS // V)
    for at in range(0, P, step):
        j[at:at + step] = np.argmin(vv[None, :] - 2.0 * (points[at:at + step] @ vertices.T), axis=1)
    return np.sqrt(((points - vertices[j]) ** 2).sum(-1)), j


def _to_polyline(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Each point's distance from the polyline through ``vertices``, through the two edges at its
    nearest vertex (exact wherever the nearest edge touches the nearest vertex)."""
    if vertices.shape[0] == 1:
        return np.linalg.norm(points - vertices[0], axis=-1)
    near, j = _nearest(points, vertices)
    best = near
    for a, b in ((np.maximum(j - 1, 0), j), (j, np.minimum(j + 1, vertices.shape[0] - 1))):
        A, B = vertices[a], vertices[b]
        ab = B - A
        length2 = (ab * ab).sum(-1)
        lam = np.clip(((points - A) * ab).sum(-1) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(points - (A + lam[:, None] * ab), axis=-1))
    return best


def from_environment(env, trajectory, *, rate_hz: float = DEFAULT_RATE_HZ) -> Deviation | None:
    """The path deviation of ``trajectory`` for an environment's robot and path; None without them.

    Parameters
    ----------
    env : alcpso.schema.Environment
    trajectory : alcpso.models.trajectory.Trajectory
    rate_hz : float

    Returns
    -------
    Deviation or None

    Examples
    --------
    >>> from alcpso.task import accuracy, environment, problem
    >>> env = environment.load()
    >>> prob = problem.TimeJerkProblem.from_environment(env)
    >>> accuracy.from_environment(env, prob.trajectory(prob.uniform_start())).max_mm > 0
    True
    """
    if env.robot is None or env.path is None:
        return None
    arm = robot.from_environment(env.robot)
    start_tip = arm.forward(np.deg2rad(np.asarray(env.robot.start_deg)))
    path = paths.from_environment(env.path, start_tip)
    places = path.plan_parameters() if env.waypoints.source == "ik" else None     # a table's are its own
    return path_deviation(trajectory, arm, path, parameters=places, rate_hz=rate_hz)


@dataclass(frozen=True)
class OrientationDeviation:
    """How far the tool's orientation strays from the orientation held (``[ik] task = "pose"``),
    sampled at ``rate_hz``: the angle of the rotation from the held orientation to the tool's, degrees."""

    max_deg: float
    rms_deg: float
    t_max_s: float
    between: tuple[int, int]
    rate_hz: float
    times: np.ndarray       # (T,) s
    angle_deg: np.ndarray   # (T,)

    def summary(self) -> dict[str, float]:
        """What ``alcpso solve --json`` reports as ``orientation_deviation_deg``."""
        return {"max": self.max_deg, "rms": self.rms_deg}


def rotation_angle_deg(R, R_d) -> np.ndarray:
    """The angle (...,) in degrees of the rotation taking R_d to R: 3 x 3 matrices, or planar angles
    (..., 1) in radians (the difference, wrapped to [0, 180])."""
    R, R_d = np.asarray(R, dtype=float), np.asarray(R_d, dtype=float)
    if R.shape[-1] == 1:
        return np.abs(np.rad2deg(np.angle(np.exp(1j * (R[..., 0] - R_d[..., 0])))))
    # atan2 of |skew part| and trace - 1 keeps the small angles accurate (arccos loses them)
    M = R @ np.swapaxes(R_d, -1, -2)
    w = np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], axis=-1)
    return np.rad2deg(np.arctan2(np.linalg.norm(w, axis=-1), np.trace(M, axis1=-2, axis2=-1) - 1.0))


def orientation_deviation(trajectory, arm, held_deg, *, rate_hz: float = DEFAULT_RATE_HZ) -> OrientationDeviation:
    """Sample ``trajectory`` at ``rate_hz`` and measure the tool's rotation from the orientation at
    the configuration ``held_deg`` (the IK's start: what ``task = "pose"`` holds).

    Parameters
    ----------
    trajectory : alcpso.models.trajectory.Trajectory
    arm : PlanarArm, DHArm or URDFArm
    held_deg : array_like (joints,)
        The configuration whose tool orientation is held, degrees (the first plan point).
    rate_hz : float

    Returns
    -------
    OrientationDeviation

    Examples
    --------
    >>> from alcpso.models import robot
    >>> from alcpso.task import environment, problem
    >>> env = environment.load()
    >>> prob = problem.TimeJerkProblem.from_environment(env)
    >>> d = orientation_deviation(prob.trajectory(prob.uniform_start()), robot.from_environment(env.robot),
    ...                           prob.waypoints[:, 0])
    >>> d.max_deg > 0
    True
    """
    times, samples = trajectory.sample(rate_hz)
    R_d = arm.orientation(np.deg2rad(np.asarray(held_deg, dtype=float)))
    angle = rotation_angle_deg(arm.orientation(np.deg2rad(samples["position"])), R_d)
    k = int(np.argmax(angle))
    plan_t = plan_point_times(trajectory)
    seg = int(np.clip(np.searchsorted(plan_t, times[k], side="right"), 1, plan_t.size - 1))
    return OrientationDeviation(max_deg=float(angle[k]), rms_deg=float(np.sqrt(np.mean(angle ** 2))),
                                t_max_s=float(times[k]), between=(seg, seg + 1), rate_hz=float(rate_hz),
                                times=times, angle_deg=angle)


def orientation_from_environment(env, problem, h=None, *, rate_hz: float = DEFAULT_RATE_HZ):
    """The orientation deviation of ``problem``'s trajectory at ``h`` when ``[ik] task = "pose"``
    holds the tool's orientation along a path; None otherwise.

    Parameters
    ----------
    env : alcpso.schema.Environment
    problem : alcpso.task.problem.TimeJerkProblem
    h : array_like, optional
        Default: the problem's uniform start.
    rate_hz : float

    Returns
    -------
    OrientationDeviation or None

    Examples
    --------
    >>> from alcpso.task import environment, problem
    >>> env = environment.load()
    >>> orientation_from_environment(env, problem.TimeJerkProblem.from_environment(env)) is None
    True
    """
    if env.robot is None or env.path is None or env.ik.task != "pose" or env.waypoints.source != "ik":
        return None
    h = problem.uniform_start() if h is None else h
    return orientation_deviation(problem.trajectory(h), robot.from_environment(env.robot), problem.waypoints[:, 0],
                                 rate_hz=rate_hz)
