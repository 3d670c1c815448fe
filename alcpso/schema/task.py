"""The task sections of an environment ([robot], [path], [waypoints], [limits], [objective]) and the
bounds every number of an environment lies within."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

# Every number of an environment (and of the CLI) lies within +-MAX_MAGNITUDE: with h >= MIN_H this keeps
# the spline's M ~ q/h^2, its jerk ~ q/h^3 and the jerk integral far from overflow (1e12 degrees or
# seconds is beyond any robot), so extreme input gets a message instead of NaN.
MAX_MAGNITUDE = 1e12
MIN_H = 1e-6           # s; the shortest interval an h may have
MIN_TOTAL_TIME = 1e-3  # s; T_m (so that T_m / n stays above MIN_H for up to 1000 intervals)
MAX_COUNT = 10**9      # whole numbers: particles, iterations, plan points, seeds
# A refined path's plan points: its spline has plan points + 1 intervals, and T_m / n >= MIN_H holds up
# to 1000 intervals (MIN_TOTAL_TIME); SLSQP's dense matrices stay within memory (~1000 variables).
MAX_PLAN_POINTS = 999
DEFAULT_MAX_PLAN_POINTS = 400


@dataclass(frozen=True)
class Robot:
    """The ``[robot]`` section: the arm whose tip follows the path.

    Attributes
    ----------
    link_lengths_mm : tuple of float
        Link lengths of a planar arm, mm (empty for the other models).
    start_deg : tuple of float
        Start configuration, one angle per joint, degrees.
    model : str
        ``"planar"`` (link_lengths_mm), ``"dh"`` (the rows of ``dh``) or ``"urdf"`` (a URDF file).
    dh : tuple of (a_mm, alpha_deg, d_mm, theta_offset_deg), optional
        Denavit-Hartenberg rows of a ``"dh"`` arm, one per revolute joint (mm and degrees).
    urdf : str, optional
        The URDF file of a ``"urdf"`` arm, resolved to an absolute path.
    base_link, tip_link : str, optional
        The chain of a ``"urdf"`` arm, from base_link to tip_link.
    gravity_m_s2 : tuple of 3 float
        Gravity in the base frame, m/s² (what the joint torques hold up).
    payload_kg : float
        A point mass carried at the tip, added to the last link of the chain (0: none).
    joint_limits : str, optional
        MoveIt's joint_limits.yaml of the arm (resolved path): limits ``[limits]`` leaves out.
    payload_com_mm : tuple of 3 float
        Where that mass sits, in the tip link's frame, mm.
    """

    link_lengths_mm: tuple[float, ...]
    start_deg: tuple[float, ...]
    model: str = "planar"
    dh: tuple[tuple[float, float, float, float], ...] | None = None
    urdf: str | None = None
    base_link: str | None = None
    tip_link: str | None = None
    gravity_m_s2: tuple[float, float, float] = (0.0, 0.0, -9.81)
    payload_kg: float = 0.0
    payload_com_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    joint_limits: str | None = None

    @property
    def joints(self) -> int:
        """The number of joints."""
        return len(self.start_deg)

    @property
    def dimension(self) -> int:
        """2 for a planar arm's tip, 3 for a spatial one."""
        return 2 if self.model == "planar" else 3


@dataclass(frozen=True)
class Path:
    """The ``[path]`` section of kind "circle": an arc in the plane or in space, timed by its central angle.

    Attributes
    ----------
    center_mm : tuple of float
        The centre, mm: 2 values (in the plane) or 3 (in space, with ``normal``).
    radius_mm : float
        The radius, mm.
    start_angle_deg : float or None
        Polar angle where a planar arc starts, degrees; None (always in space): where the start
        configuration's tip projects onto the circle.
    turn_deg : float
        Central angle travelled, degrees.
    ramp_deg : float
        Central angle of each acceleration ramp, degrees (at most half of turn_deg).
    ramp_time_s : float
        Duration of each ramp, s.
    plan_points : int
        Plan points along the path, both ends included (at least 2).
    normal : tuple of 3 float, optional
        Axis of a circle in space (counter-clockwise about it); None in the plane.
    deviation_mm : float or None
        Optional tolerance: plan points are added (``alcpso.solvers.tolerance``) until the tool, sampled at
        1 kHz, stays within this distance of the path; None keeps ``plan_points`` as given.
    max_plan_points : int or None
        The most plan points the refinement may use (default ``DEFAULT_MAX_PLAN_POINTS``; at least
        ``plan_points``, at most ``MAX_PLAN_POINTS``).
    orientation_deviation_deg : float or None
        With ``[ik] task = "pose"``: a tolerance on how far the tool's orientation strays from the held
        one between plan points, degrees; None: reported, not refined on.
    close_in_start : bool
        A closed path whose last plan point is its first one, joints and all: the IK's drift (5.7 deg on a
        redundant arm's full circle) would otherwise move every repeated cycle.
    """

    center_mm: tuple[float, ...]
    radius_mm: float
    start_angle_deg: float | None = field(metadata={"sign": None})
    turn_deg: float
    ramp_deg: float
    ramp_time_s: float
    plan_points: int = field(metadata={"minimum": 2})
    normal: tuple[float, float, float] | None = None
    deviation_mm: float | None = None
    max_plan_points: int | None = field(default=None, metadata={"minimum": 2})
    orientation_deviation_deg: float | None = None
    close_in_start: bool = False

    kind = "circle"

    @property
    def dimension(self) -> int:
        """2 for a circle in the plane, 3 in space."""
        return len(self.center_mm)


@dataclass(frozen=True)
class Segments:
    """The ``[path]`` section of kind "line" or "polyline": straight segments timed by arc length.

    Attributes
    ----------
    kind : str
        ``"line"`` (from start_mm to end_mm) or ``"polyline"`` (through points_mm).
    points_mm : tuple of tuple of float
        The corners, mm, 2 (planar) or 3 (spatial) coordinates each; a line has two.
    ramp_mm : float
        Arc length of each acceleration ramp, mm (at most half of the path's length).
    ramp_time_s : float
        Duration of each ramp, s.
    plan_points : int
        Plan points along the path, both ends included (at least 2).
    corner_radius_mm : float
        Each inner corner is blended by a circular arc of this radius, tangent to both segments
        (0: sharp corners). The path the tool must follow, and ``deviation_mm`` is measured from, is
        the blended one.
    deviation_mm : float or None
        Optional tolerance: plan points are added (``alcpso.solvers.tolerance``) until the tool, sampled at
        1 kHz, stays within this distance of the path; None keeps ``plan_points`` as given.
    max_plan_points : int or None
        The most plan points the refinement may use (default ``DEFAULT_MAX_PLAN_POINTS``; at least
        ``plan_points``, at most ``MAX_PLAN_POINTS``).
    orientation_deviation_deg : float or None
        With ``[ik] task = "pose"``: a tolerance on how far the tool's orientation strays from the held
        one between plan points, degrees; None: reported, not refined on.
    close_in_start : bool
        A closed path whose last plan point is its first one, joints and all: the IK's drift (5.7 deg on a
        redundant arm's full circle) would otherwise move every repeated cycle.
    """

    kind: str
    points_mm: tuple[tuple[float, ...], ...]
    ramp_mm: float
    ramp_time_s: float
    plan_points: int = field(metadata={"minimum": 2})
    corner_radius_mm: float = field(default=0.0, metadata={"sign": "nonnegative"})
    deviation_mm: float | None = None
    max_plan_points: int | None = field(default=None, metadata={"minimum": 2})
    orientation_deviation_deg: float | None = None
    close_in_start: bool = False

    @property
    def dimension(self) -> int:
        """2 for a planar path, 3 for a spatial one."""
        return len(self.points_mm[0])


@dataclass(frozen=True)
class Waypoints:
    """The ``[waypoints]`` section: where the plan points come from.

    Attributes
    ----------
    source : str
        ``"table"`` (joints_deg as given) or ``"ik"`` (integrated from [robot], [path] and [ik]).
    joints_deg : tuple of tuple of float or None
        Joint angles at the plan points, degrees, shape (joints, plan points); None when source = "ik".
    start_velocity_deg_s, start_acceleration_deg_s2, end_velocity_deg_s, end_acceleration_deg_s2 : tuple or None
        The state of every joint where the trajectory starts and ends (None: at rest), so that a plan can
        start from a moving robot or hand over to another at speed.
    """

    source: str
    joints_deg: tuple[tuple[float, ...], ...] | None
    start_velocity_deg_s: tuple[float, ...] | None = None
    start_acceleration_deg_s2: tuple[float, ...] | None = None
    end_velocity_deg_s: tuple[float, ...] | None = None
    end_acceleration_deg_s2: tuple[float, ...] | None = None

    @property
    def ends(self) -> tuple | None:
        """(v0, a0, v1, a1), each a tuple or None, or None when every end is at rest."""
        out = (self.start_velocity_deg_s, self.start_acceleration_deg_s2, self.end_velocity_deg_s,
               self.end_acceleration_deg_s2)
        return None if all(x is None for x in out) else out


@dataclass(frozen=True)
class Limits:
    """The ``[limits]`` section: kinematic limits, one value per joint, and the time budget.

    Attributes
    ----------
    velocity_deg_s : tuple of float
        Velocity limit of each joint, deg/s.
    acceleration_deg_s2 : tuple of float
        Acceleration limit of each joint, deg/s².
    jerk_deg_s3 : tuple of float
        Jerk limit of each joint, deg/s³.
    total_time_s : float
        Upper bound T_m on the trajectory's duration, s.
    torque_nm : tuple of float or None
        Torque limit of each joint, N m, from the robot's inertias and gravity (None: no torque limit).
    position_deg : tuple of (float, float) or None
        Range (lower, upper) of each joint, degrees; ±inf for a side without a bound (a continuous
        joint). None: no ranges. A URDF arm's ranges are its revolute joints' ``<limit lower upper>``.
    torque_rate_nm_s : tuple of float or None
        Limit on the rate of change of each joint's torque, N m/s, for a URDF arm with inertias (None:
        no such limit).
    """

    velocity_deg_s: tuple[float, ...]
    acceleration_deg_s2: tuple[float, ...]
    jerk_deg_s3: tuple[float, ...]
    total_time_s: float
    torque_nm: tuple[float, ...] | None = None
    position_deg: tuple[tuple[float, float], ...] | None = None
    torque_rate_nm_s: tuple[float, ...] | None = None

    @property
    def bounded_joints(self) -> tuple[int, ...]:
        """The joints whose range bounds at least one side."""
        if self.position_deg is None:
            return ()
        return tuple(j for j, (lo, hi) in enumerate(self.position_deg) if math.isfinite(lo) or math.isfinite(hi))


@dataclass(frozen=True)
class Objective:
    """The ``[objective]`` section: the weighted time-jerk objective.

    Attributes
    ----------
    alpha : float or None
        Elastic coefficient α of the sum of squared jerks (s⁵/deg², so that it adds to seconds); None
        (``"auto"``, or left out): balanced on the task's plan points and limits, so that K_T means the same
        on every task (``alcpso.task.problem.balanced_alpha``).
    k_t : tuple of float
        Time weightings K_T in [0, 1] to run (K_J = 1 - K_T), each once.
    k_e : float
        Weight of the energy term, the integral of the summed squared joint torques (s per N² m² s,
        so that it adds to seconds); 0: none. Needs a robot with inertias.
    """

    alpha: float | None
    k_t: tuple[float, ...]
    k_e: float = 0.0
