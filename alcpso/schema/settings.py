"""The settings sections of an environment ([ik], [seeds], [alcpso], [penalty], [sqp], [recommended]):
what each solver reads, with the rules of their values (see ``alcpso.schema``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

INITS = ("simplex", "box", "feasible")       # [alcpso] init: where fresh swarms are drawn
EDGES = ("absorb", "reflect", "clamp")       # [alcpso]/[penalty] edge: what the box edge does
GRADIENTS = ("exact", "fd")                  # [sqp] gradient: analytic or central differences
IK_TASKS = ("position", "pose")              # [ik] task: the tip alone, or the tip and its orientation


def _rule(**metadata: Any) -> Any:
    """A field carrying the reader's rule for it (see the module's docstring)."""
    return field(metadata=metadata)


def _nonnegative() -> Any:
    return _rule(sign="nonnegative")


def _lo_fraction() -> Any:
    return _rule(rule=(lambda v: v < 1, "must be < 1, got {value:g} (the box h_i >= lo_fraction * T_m / n "
                                        "leaves no room under sum(h) <= T_m otherwise)"))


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
    range_gain : float
        Null-space velocity, rad/s, that pushes a redundant arm back at a joint range's bound (from the
        range's last 10 %, growing quadratically); 0: off.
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
    range_gain: float = field(default=1.0, metadata={"sign": "nonnegative"})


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
    large_intervals : int
        From this many intervals on, the large-scale path (IPOPT on the sparse formulation, needs casadi:
        the extra ``dense``) replaces SLSQP.
    large_tol : float
        IPOPT's tolerance on the large-scale path (its scaled NLP error, > 0).
    large_max_iter : int
        IPOPT iterations on the large-scale path.
    """

    pool: int
    polish: int
    polish_intervals: int
    distinct: float
    large_intervals: int = field(metadata={"minimum": 3})
    large_tol: float
    large_max_iter: int
