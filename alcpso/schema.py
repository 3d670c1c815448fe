"""The typed sections of an environment: what a validated ``environment.toml`` holds.

Plain frozen dataclasses, importing nothing of this package, so that the models (robot, paths) and
the solvers can name their settings without the TOML reading (``alcpso.environment``) above them.
A field's rule for the reader (sign, least whole number, choices, a bound with its reason) is declared
with the field in ``metadata``:

- ``sign``: ``"positive"`` (the default for a number), ``"nonnegative"`` (the default for a list of
  numbers) or ``None``;
- ``minimum``: the least value of a whole number (default 1);
- ``empty``: a list may be empty (default: it may not);
- ``choices``: the strings allowed (``said``: how the message lists them, default "one of a, b");
- ``rule``: ``(test, message)``, a further test of the value and the message when it fails
  (``{value}`` in it is the value read).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

# Every number of an environment (and of the CLI) lies within +-MAX_MAGNITUDE: with h >= MIN_H this keeps
# the spline's M ~ q/h^2, its jerk ~ q/h^3 and the jerk integral far from overflow (1e12 degrees or
# seconds is beyond any robot), so extreme input gets a message instead of NaN.
MAX_MAGNITUDE = 1e12
MIN_H = 1e-6           # s; the shortest interval an h may have
MIN_TOTAL_TIME = 1e-3  # s; T_m (so that T_m / n stays above MIN_H for up to 1000 intervals)
MAX_COUNT = 10**9      # whole numbers: particles, iterations, plan points, seeds
INITS = ("simplex", "box", "feasible")       # [alcpso] init: where fresh swarms are drawn
EDGES = ("absorb", "reflect", "clamp")       # [alcpso]/[penalty] edge: what the box edge does
GRADIENTS = ("exact", "fd")                  # [sqp] gradient: analytic or central differences
IK_TASKS = ("position", "pose")              # [ik] task: the tip alone, or the tip and its orientation


def describe(file: str | None, overrides: str, label: str) -> str:
    """What messages call an environment (``Environment.source``): the file, or the label of one built
    in memory, and the overrides merged over it, if any."""
    name = file if file is not None else label
    return f"{name} (overrides: {overrides})" if overrides else name


def _rule(**metadata: Any) -> Any:
    """A field carrying the reader's rule for it (see the module's docstring)."""
    return field(metadata=metadata)


def _nonnegative() -> Any:
    return _rule(sign="nonnegative")


def _lo_fraction() -> Any:
    return _rule(rule=(lambda v: v < 1, "must be < 1, got {value:g} (the box h_i >= lo_fraction * T_m / n "
                                        "leaves no room under sum(h) <= T_m otherwise)"))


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
    """

    link_lengths_mm: tuple[float, ...]
    start_deg: tuple[float, ...]
    model: str = "planar"
    dh: tuple[tuple[float, float, float, float], ...] | None = None
    urdf: str | None = None
    base_link: str | None = None
    tip_link: str | None = None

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
    """

    center_mm: tuple[float, ...]
    radius_mm: float
    start_angle_deg: float | None = field(metadata={"sign": None})
    turn_deg: float
    ramp_deg: float
    ramp_time_s: float
    plan_points: int = field(metadata={"minimum": 2})
    normal: tuple[float, float, float] | None = None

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
    """

    kind: str
    points_mm: tuple[tuple[float, ...], ...]
    ramp_mm: float
    ramp_time_s: float
    plan_points: int = field(metadata={"minimum": 2})

    @property
    def dimension(self) -> int:
        """2 for a planar path, 3 for a spatial one."""
        return len(self.points_mm[0])


@dataclass(frozen=True)
class IKSettings:
    """The ``[ik]`` section: damped-least-squares configuration control (paper eq. 11).

    Attributes
    ----------
    damping : float
        Damping λ of the least squares (λ² W⁻¹ added to J W_q⁻¹ Jᵀ).
    gain : float
        Feedback gain on the task error, 1/s.
    task_weights : tuple of float
        Weight of each task row: mm⁻² for position rows, rad⁻² (scaled) for orientation rows.
    joint_weights : tuple of float
        Weight of each joint, one per joint (> 0, they are inverted).
    additional_task : tuple of float
        Row of the paper's additional task, one value per joint; empty: no additional task row.
    rtol, atol : float
        Relative and absolute tolerance of the ODE integration (atol in degrees).
    task : str
        ``"position"`` (tip position and the additional task row) or ``"pose"`` (hold the start
        orientation too).
    tolerance_mm : float
        Largest tip error allowed along the path, mm.
    max_evaluations : int
        Right-hand sides the integration may spend before giving up.
    """

    damping: float
    gain: float
    task_weights: tuple[float, ...]
    joint_weights: tuple[float, ...]
    additional_task: tuple[float, ...] = field(metadata={"sign": None, "empty": True})
    rtol: float = field(metadata={"rule": (lambda v: 1e-13 <= v < 1,
                                           "must lie in [1e-13, 1) (the ODE solver cannot go below machine "
                                           "precision), got {value:g}")})
    atol: float
    task: str = field(default="position", metadata={"choices": IK_TASKS, "said": '"position" or "pose"'})
    tolerance_mm: float = 0.1
    max_evaluations: int = 20000


@dataclass(frozen=True)
class Waypoints:
    """The ``[waypoints]`` section: where the plan points come from.

    Attributes
    ----------
    source : str
        ``"table"`` (joints_deg as given) or ``"ik"`` (integrated from [robot], [path] and [ik]).
    joints_deg : tuple of tuple of float or None
        Joint angles at the plan points, degrees, shape (joints, plan points); None when source = "ik".
    """

    source: str
    joints_deg: tuple[tuple[float, ...], ...] | None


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
    """

    velocity_deg_s: tuple[float, ...]
    acceleration_deg_s2: tuple[float, ...]
    jerk_deg_s3: tuple[float, ...]
    total_time_s: float


@dataclass(frozen=True)
class Objective:
    """The ``[objective]`` section: the weighted time-jerk objective.

    Attributes
    ----------
    alpha : float
        Elastic coefficient α of the sum of squared jerks (s⁵/deg², so that it adds to seconds).
    k_t : tuple of float
        Time weightings K_T in [0, 1] to run (K_J = 1 - K_T), each once.
    """

    alpha: float
    k_t: tuple[float, ...]


@dataclass(frozen=True)
class Seeds:
    """The ``[seeds]`` section.

    Attributes
    ----------
    default : int
        Seed of a single run (>= 0).
    robustness : int
        Number of seeds of the robustness study.
    """

    default: int = field(metadata={"minimum": 0})
    robustness: int


@dataclass(frozen=True)
class ALCPSOSettings:
    """The ``[alcpso]`` section: the paper's augmented-Lagrangian constriction PSO.

    Attributes
    ----------
    particles : int
        Swarm size.
    k_max : int
        Generations of each inner PSO run.
    nu_max : int
        Outer (multiplier) iterations.
    lambda0 : float
        Initial Lagrange multipliers (>= 0).
    r0 : float
        Initial penalty factor.
    eps, eps_g : float
        Stopping tolerances on the objective's change and on the constraints.
    c1, c2 : float
        Acceleration coefficients (c1 + c2 > 4 for the constriction factor).
    lo_fraction : float
        Search box h_i in [lo_fraction * T_m / n, T_m] (< 1).
    init : str
        Fresh swarm positions: ``"simplex"`` (sum h <= T_m), ``"box"`` or ``"feasible"``.
    velocity0 : float
        Initial velocity v0 = velocity0 * (U(box) - x0) (>= 0).
    edge : str
        What the box edge does to a particle: ``"absorb"``, ``"reflect"`` or ``"clamp"``.
    eq9_stop : bool
        Stop after generation 1 when its best is feasible (eq. 9 alone).
    """

    particles: int
    k_max: int
    nu_max: int
    lambda0: float = _nonnegative()
    r0: float
    eps: float
    eps_g: float
    c1: float
    c2: float
    lo_fraction: float = _lo_fraction()
    init: str = field(metadata={"choices": INITS})
    velocity0: float = _nonnegative()
    edge: str = field(metadata={"choices": EDGES})
    eq9_stop: bool


@dataclass(frozen=True)
class PenaltySettings:
    """The ``[penalty]`` section: the interior-penalty PSO (the paper's comparison).

    Attributes
    ----------
    particles : int
        Swarm size.
    k_max : int
        Generations of each inner PSO run.
    nu_max : int
        Outer (penalty) iterations.
    r0 : float
        Initial penalty factor.
    eps : float
        Stopping tolerance on the objective's change.
    shrink : float
        Factor r shrinks by each outer step (< 1).
    c1, c2 : float
        Acceleration coefficients (c1 + c2 > 4).
    lo_fraction : float
        Search box h_i in [lo_fraction * T_m / n, T_m] (< 1).
    velocity0 : float
        Initial velocity factor (>= 0).
    edge : str
        ``"absorb"``, ``"reflect"`` or ``"clamp"``.
    """

    particles: int
    k_max: int
    nu_max: int
    r0: float
    eps: float
    shrink: float = _rule(rule=(lambda v: v < 1, "must be < 1 (r shrinks each outer step), got {value:g}"))
    c1: float
    c2: float
    lo_fraction: float = _lo_fraction()
    velocity0: float = _nonnegative()
    edge: str = field(metadata={"choices": EDGES})


@dataclass(frozen=True)
class SQPSettings:
    """The ``[sqp]`` section: SLSQP from several starts.

    Attributes
    ----------
    maxiter : int
        Iterations of each SLSQP run.
    ftol : float
        SLSQP's tolerance on the objective.
    starts : int
        Number of starts.
    fd_step : float
        Relative central-difference step (< 0.5).
    lo_fraction : float
        Box h_i >= lo_fraction * T_m / n (< 1).
    gradient : str
        ``"exact"`` (analytic, through the spline) or ``"fd"`` (central differences).
    screen : float
        SLSQP sees the constraints with c < screen (0: all of them; >= 0).
    """

    maxiter: int
    ftol: float
    starts: int
    fd_step: float = _rule(rule=(lambda v: v < 0.5, "must be < 0.5 (a relative step), got {value:g}"))
    lo_fraction: float = _lo_fraction()
    gradient: str = field(metadata={"choices": GRADIENTS})
    screen: float = _nonnegative()


@dataclass(frozen=True)
class RecommendedSettings:
    """The ``[recommended]`` section: a feasible random pool polished by SLSQP.

    Attributes
    ----------
    pool : int
        Feasible random points drawn and evaluated (one batch).
    polish : int
        SLSQP runs from the pool's best distinct points, at most.
    polish_intervals : int
        ... and at most ceil(polish_intervals / n) runs, n intervals.
    distinct : float
        Shapes h / sum(h) closer than distinct / n (max norm) count as one.
    """

    pool: int
    polish: int
    polish_intervals: int
    distinct: float


@dataclass(frozen=True)
class Environment:
    """A validated experiment environment: the task sections, the settings, and where it came from.

    Attributes
    ----------
    waypoints : Waypoints
    limits : Limits
    objective : Objective
    robot : Robot or None
        None for a joint-space task (plan points given as a table).
    path : Path or Segments or None
        The ``[path]`` section (not a file path; see ``file``).
    ik : IKSettings
    seeds : Seeds
    alcpso : ALCPSOSettings
    penalty : PenaltySettings
    sqp : SQPSettings
    recommended : RecommendedSettings
    file : str or None
        The TOML file read (None for one built in memory). Not ``path``: that is the [path] section.
    overrides : str
        The overrides merged over the file, as ``alcpso.k_max=20, ...``; empty for none.
    label : str
        What messages call an environment built in memory (``from_dict(..., source=...)``).
    """

    waypoints: Waypoints
    limits: Limits
    objective: Objective
    robot: Robot | None
    path: Path | Segments | None
    ik: IKSettings
    seeds: Seeds
    alcpso: ALCPSOSettings
    penalty: PenaltySettings
    sqp: SQPSettings
    recommended: RecommendedSettings
    file: str | None = None
    overrides: str = ""
    label: str = "<memory>"

    @property
    def source(self) -> str:
        """What messages call this environment: the file (or label) and the overrides, if any."""
        return describe(self.file, self.overrides, self.label)

    @property
    def joints(self) -> int:
        """The number of joints (rows of the plan points)."""
        if self.waypoints.joints_deg is not None:
            return len(self.waypoints.joints_deg)
        assert self.robot is not None
        return self.robot.joints

    def with_changes(self, **sections: Any) -> "Environment":
        """A copy with whole sections replaced (for sweeps: ``env.with_changes(limits=...)``)."""
        return replace(self, **sections)
