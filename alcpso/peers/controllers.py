"""What a user would otherwise run: ruckig and toppra on the same plan points and limits.

- ``ruckig_trajectory``: jerk-limited, minimum time, **stopping at each plan point**. Ruckig's community
  version plans one state-to-state motion (waypoints in between need its Pro version), so the plan is a
  sequence of rest-to-rest motions, one per pair of consecutive plan points, each time-optimal under
  the velocity, acceleration and jerk limits of every joint.
- ``toppra_trajectory``: the time-optimal parameterisation (TOPP-RA) of one path through all the plan
  points under the velocity and acceleration limits (toppra has no jerk limit). The path is toppra's own
  ``SplineInterpolator``: a scipy cubic spline with not-a-knot ends, through the plan points in joint
  space, its parameter the chord length between consecutive plan points (degrees), scaled to [0, 1].
  It starts and ends at rest (path speed 0) and is not made to stop at the plan points.

Both come back sampleable like :class:`alcpso.models.trajectory.Trajectory` (``traj(t, order)`` for q, v, a,
jerk; ``duration``; ``sample(rate_hz)``), in degrees and seconds. ruckig and toppra are the optional
extra ``controller``, imported only inside the functions that use them. The dense check of any of
them against the limits, and the controller's file, are :mod:`alcpso.models.samples`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..base.errors import InputError
from ..models.samples import limit_arrays
from ..models.trajectory import ORDERS, Trajectory, sample_times
from ..schema import Limits

EXTRA = "controller"


def _import(name: str):
    """The peer library, or one line naming the extra that brings it."""
    import importlib

    try:
        return importlib.import_module(name)
    except ImportError:
        raise InputError(f"{name} is not installed: it comes with the optional extra '{EXTRA}' "
                         f"(pip install \"alcpso[{EXTRA}]\")") from None


def available() -> dict[str, bool]:
    """Which peer libraries are importable here, without importing alcpso's wrappers' heavy parts."""
    import importlib.util

    return {name: importlib.util.find_spec(name) is not None for name in ("ruckig", "toppra")}


def _points(plan_points_deg) -> np.ndarray:
    W = np.asarray(plan_points_deg, dtype=float)
    if W.ndim != 2 or W.shape[1] < 2:
        raise InputError(f"plan points must be (joints, points) with at least 2 points, got shape {W.shape}")
    if not np.all(np.isfinite(W)):
        raise InputError("plan points must be finite (found NaN or infinity)")
    return W


def _check(plan_points_deg, limits: Limits) -> np.ndarray:
    W = _points(plan_points_deg)
    if len(limits.velocity_deg_s) != W.shape[0]:
        raise InputError(f"limits are given for {len(limits.velocity_deg_s)} joints, plan points have {W.shape[0]}")
    return W


@dataclass(frozen=True)
class Timed:
    """A peer's trajectory and the times it passes the plan points.

    Sampleable as :class:`alcpso.models.trajectory.Trajectory` is (``traj(t, order)``, ``sample(rate_hz)``,
    ``duration``, ``joints``). ``knot_times`` lays the plan times out as alcpso's own spline does,
    with its two virtual knots (repeated end times here), so ``alcpso.task.accuracy.path_deviation`` reads
    the plan points of a peer as it reads ours and names the same two between which the worst is.
    """

    trajectory: object         # Trajectory or RetimedPath
    plan_times: np.ndarray     # (points,) s

    @property
    def duration(self) -> float:
        return self.trajectory.duration

    @property
    def joints(self) -> int:
        return self.trajectory.joints

    @property
    def knot_times(self) -> np.ndarray:
        t = self.plan_times
        return np.concatenate([t[:1], t[:1], t[1:-1], t[-1:], t[-1:]])

    def __call__(self, t, order: int = 0) -> np.ndarray:
        return self.trajectory(t, order)

    def sample(self, rate_hz: float):
        return self.trajectory.sample(rate_hz)


# ---------------------------------------------------------------------------------------------
# ruckig


def ruckig_trajectory(plan_points_deg, limits: Limits, synchronization: str = "time") -> Timed:
    """Rest-to-rest jerk-limited minimum-time motions from each plan point to the next (ruckig).

    Each motion is ruckig's: every joint's own time-optimal profile (at most seven phases of constant
    jerk), slowed to the slowest joint's duration. ``synchronization = "time"`` is ruckig's default
    (the joints end together, each on its own profile); ``"phase"`` gives every joint the same phase
    durations, so between two plan points the motion is a straight line in joint space.

    Parameters
    ----------
    plan_points_deg : array (joints, points)
        Plan points, degrees.
    limits : alcpso.schema.Limits
        Per-joint velocity, acceleration and jerk limits (deg/s, deg/s², deg/s³).
    synchronization : {"time", "phase"}
        Ruckig's synchronisation of the joints within one motion.

    Returns
    -------
    Timed
        A piecewise cubic in time (exactly ruckig's profiles), at rest at every plan point, with the
        times it passes them.

    Examples
    --------
    >>> from alcpso.task.environment import Limits
    >>> traj = ruckig_trajectory([[0.0, 10.0]], Limits((3.0,), (3.0,), (5.0,), 60.0))
    >>> round(traj.duration, 4)      # 10 deg at 3 deg/s, 3 deg/s^2, 5 deg/s^3
    4.9333
    """
    ruckig = _import("ruckig")
    W = _check(plan_points_deg, limits)
    sync = {"time": ruckig.Synchronization.Time, "phase": ruckig.Synchronization.Phase}
    if synchronization not in sync:
        raise InputError(f"synchronization must be one of {', '.join(sync)}, got {synchronization!r}")
    N, K = W.shape
    lim = limit_arrays(limits)
    otg = ruckig.Ruckig(N)
    starts, jerks, states = [], [], []           # per segment: (N, 7) phase starts, jerks, (N, 7, 3) p, v, a
    t0, plan_times = 0.0, [0.0]
    for k in range(K - 1):
        if np.array_equal(W[:, k], W[:, k + 1]):  # nothing to move
            continue
        inp = ruckig.InputParameter(N)
        inp.current_position = W[:, k].tolist()
        inp.target_position = W[:, k + 1].tolist()
        inp.current_velocity = inp.current_acceleration = [0.0] * N
        inp.target_velocity = inp.target_acceleration = [0.0] * N
        inp.max_velocity = lim["velocity"].tolist()
        inp.max_acceleration = lim["acceleration"].tolist()
        inp.max_jerk = lim["jerk"].tolist()
        inp.synchronization = sync[synchronization]
        out = ruckig.Trajectory(N)
        result = otg.calculate(inp, out)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise RuntimeError(f"ruckig could not plan plan point {k + 1} -> {k + 2}: {result}")
        profiles = out.profiles[0]
        for p in profiles:
            if p.brake.duration > 0 or p.accel.duration > 0:   # at rest within the limits: never
                raise RuntimeError("ruckig returned a brake or acceleration pre-profile for a rest-to-rest motion")
        durations = np.array([list(p.t) for p in profiles])                 # (N, 7)
        starts.append(t0 + np.concatenate([np.zeros((N, 1)), np.cumsum(durations, axis=1)[:, :-1]], axis=1))
        jerks.append(np.array([list(p.j) for p in profiles]))
        states.append(np.stack([[list(p.p)[:7], list(p.v)[:7], list(p.a)[:7]] for p in profiles]).transpose(0, 2, 1))
        t0 += out.duration
        plan_times.append(t0)
    if not starts:
        raise InputError("plan points are all equal: there is nothing to move")
    return Timed(_piecewise(np.concatenate(starts, 1), np.concatenate(jerks, 1), np.concatenate(states, 1), t0,
                            W[:, -1]), np.array(plan_times))


def _piecewise(starts, jerks, states, duration, end) -> Trajectory:
    """One Trajectory from per-joint phases of constant jerk that start at different times.

    starts (N, P) phase start times, jerks (N, P), states (N, P, 3) position, velocity, acceleration at
    each phase's start. The knots are the union of every joint's phase boundaries.
    """
    knots = np.unique(np.append(starts.ravel(), duration))
    keep = np.append(np.diff(knots) > 1e-9, True)        # drop boundaries that differ by rounding only
    keep[-1] = True
    knots = knots[keep]
    if len(knots) > 1 and knots[-1] - knots[-2] <= 1e-9:
        knots = np.delete(knots, -2)
    left, mid = knots[:-1], 0.5 * (knots[:-1] + knots[1:])
    N = starts.shape[0]
    rows = np.arange(N)[:, None]
    # the phase of each joint that holds each interval: the last one starting at or before its middle
    idx = np.stack([np.searchsorted(starts[j], mid, side="right") - 1 for j in range(N)])   # (N, n)
    d = left[None, :] - starts[rows, idx]
    j = jerks[rows, idx]
    p, v, a = (states[rows, idx, c] for c in range(3))
    q0 = p + d * (v + d * (a / 2.0 + d * j / 6.0))
    v0 = v + d * (a + d * j / 2.0)
    a0 = a + d * j
    coefficients = np.stack([j / 6.0, a0 / 2.0, v0, q0]).transpose(0, 2, 1)      # (4, n, N)
    positions = np.concatenate([q0, np.asarray(end, float)[:, None]], axis=1)
    accelerations = np.concatenate([a0, np.zeros((N, 1))], axis=1)
    return Trajectory(knots, positions, accelerations, coefficients)


# ---------------------------------------------------------------------------------------------
# toppra


@dataclass(frozen=True)
class RetimedPath:
    """A path q(s) timed by s(t) with constant path acceleration between gridpoints (toppra's
    ``ParametrizeConstAccel``), evaluated for many times at once, jerk included.

    Inside a grid segment s⃛ = 0, so q⃛ = q‴(s) ṡ³ + 3 q″(s) ṡ s̈; at the gridpoints s̈ jumps, and
    so does the joint acceleration: this trajectory's jerk is unbounded there.
    """

    spline: object             # scipy CubicSpline q(s), (points,) -> (points, joints)
    gridpoints: np.ndarray     # (m,) s at the grid
    sd: np.ndarray             # (m,) path speed at the grid
    times: np.ndarray          # (m,) time at the grid
    sdd: np.ndarray            # (m - 1,) constant path acceleration per segment

    @classmethod
    def from_grid(cls, spline, gridpoints, sd) -> RetimedPath:
        s, sd = np.asarray(gridpoints, float), np.maximum(np.asarray(sd, float), 0.0)
        ds = np.diff(s)
        dt = 2.0 * ds / (sd[:-1] + sd[1:])           # toppra's formulas, vectorised
        return cls(spline, s, sd, np.concatenate([[0.0], np.cumsum(dt)]), (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds))

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def joints(self) -> int:
        return int(np.asarray(self.spline.c).shape[-1])

    def __call__(self, t, order: int = 0) -> np.ndarray:
        if order not in ORDERS:
            raise ValueError(f"order must be one of 0, 1, 2, 3 (q, v, a, jerk), got {order!r}")
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        i = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.sdd) - 1)
        tau = t - self.times[i]
        u = self.sdd[i]
        sd = self.sd[i] + u * tau
        s = np.minimum(self.gridpoints[i] + tau * (self.sd[i] + 0.5 * u * tau), self.gridpoints[-1])
        sd, u = sd[..., None], u[..., None]
        if order == 0:
            return self.spline(s)
        if order == 1:
            return self.spline(s, 1) * sd
        if order == 2:
            return self.spline(s, 2) * sd ** 2 + self.spline(s, 1) * u
        return self.spline(s, 3) * sd ** 3 + 3.0 * self.spline(s, 2) * sd * u

    def sample(self, rate_hz: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Times at ``rate_hz`` from 0 to the end (the end included) and q, v, a, jerk there."""
        t = sample_times(self.duration, rate_hz)
        return t, {name: self(t, order) for order, name in ORDERS.items()}


def toppra_path(plan_points_deg, bc_type: str = "not-a-knot"):
    """toppra's geometric path through the plan points and its path parameter at each plan point.

    Returns ``(path, s)``: a ``toppra.SplineInterpolator`` (scipy ``CubicSpline`` with ``bc_type``)
    and s, the joint-space chord length up to each plan point over the whole chord length.
    """
    toppra = _import("toppra")
    W = _points(plan_points_deg)
    chord = np.linalg.norm(np.diff(W, axis=1), axis=0)
    if np.any(chord == 0):
        k = int(np.flatnonzero(chord == 0)[0])
        raise InputError(f"plan points {k + 1} and {k + 2} are equal: a path through them needs distinct "
                         "consecutive points")
    s = np.concatenate([[0.0], np.cumsum(chord)]) / chord.sum()
    s[-1] = 1.0                                  # exactly: toppra checks the grid's ends against the path's
    return toppra.SplineInterpolator(s, W.T, bc_type=bc_type), s


def toppra_trajectory(plan_points_deg, limits: Limits, output: str = "spline", grid: int = 1000,
                      bc_type: str = "not-a-knot", dynamics=None, torque_nm=None):
    """Time-optimal parameterisation (TOPP-RA) of the spline through the plan points, at rest at both ends.

    The velocity and acceleration limits of every joint are imposed at ``grid + 1`` equally spaced
    values of the path parameter plus the plan points (``JointAccelerationConstraint`` in toppra's
    interpolation scheme); toppra knows no jerk limit. ``output`` picks how toppra turns the path
    speeds at the grid into a trajectory: ``"spline"`` (toppra's default, ``ParametrizeSpline``: a cubic
    spline in time through the gridpoints' positions, continuous acceleration) or ``"const_accel"``
    (``ParametrizeConstAccel``: constant path acceleration per grid segment, exact at the grid but with
    steps in acceleration).

    Parameters
    ----------
    plan_points_deg : array (joints, points)
        Plan points, degrees.
    limits : alcpso.schema.Limits
        Per-joint limits; the jerk limits are not used.
    output : {"spline", "const_accel"}
        toppra's parametriser.
    grid : int
        Grid segments along the path (toppra's discretisation).
    bc_type : str
        End conditions of the path spline (scipy ``CubicSpline``).
    dynamics : alcpso.models.dynamics.ArmDynamics, optional
        With ``torque_nm``: toppra's ``JointTorqueConstraint`` as well, its inverse dynamics our RNEA
        (the path is in degrees, so toppra hands it degrees; no dry friction), in the same
        interpolation scheme, at the same gridpoints.
    torque_nm : per-joint floats, optional
        The torque limits, N m.

    Returns
    -------
    Timed
        A Trajectory (``"spline"``) or a RetimedPath (``"const_accel"``), with the times it passes the
        plan points.

    Examples
    --------
    >>> from alcpso import load
    >>> env = load()
    >>> from alcpso.task.waypoints import plan_points
    >>> traj = toppra_trajectory(plan_points(env), env.limits)
    >>> 15 < traj.duration < 30
    True
    """
    toppra = _import("toppra")
    import toppra.algorithm as algo
    import toppra.constraint as constraint
    from scipy.interpolate import CubicSpline

    if output not in ("spline", "const_accel"):
        raise InputError(f"output must be \"spline\" or \"const_accel\", got {output!r}")
    if isinstance(grid, bool) or not isinstance(grid, (int, np.integer)) or grid < 2:
        raise InputError(f"grid must be a whole number >= 2, got {grid!r}")
    W = _check(plan_points_deg, limits)
    path, s = toppra_path(W, bc_type)
    lim = limit_arrays(limits)
    even = np.linspace(0.0, 1.0, grid + 1)
    near = np.abs(even[:, None] - s[None, :]).min(axis=1) < 1e-6 / grid    # a plan point stands in for it
    gridpoints = np.union1d(even[~near], s)
    constraints = [constraint.JointVelocityConstraint(np.stack([-lim["velocity"], lim["velocity"]], axis=1)),
                   constraint.JointAccelerationConstraint(
                       np.stack([-lim["acceleration"], lim["acceleration"]], axis=1),
                       discretization_scheme=constraint.DiscretizationType.Interpolation)]
    if (dynamics is None) != (torque_nm is None):
        raise InputError("dynamics and torque_nm go together: give both for a torque constraint, or neither")
    if torque_nm is not None:
        tau = np.broadcast_to(np.asarray(torque_nm, float), (W.shape[0],))
        if not np.all(np.isfinite(tau) & (tau > 0)):
            raise InputError(f"torque_nm must be positive and finite, got {list(torque_nm)}")
        constraints.append(constraint.JointTorqueConstraint(
            dynamics.torques, np.stack([-tau, tau], axis=1), np.zeros(W.shape[0]),
            discretization_scheme=constraint.DiscretizationType.Interpolation))
    instance = algo.TOPPRA(constraints, path, gridpoints=gridpoints, solver_wrapper="seidel",
                           parametrizer="ParametrizeSpline" if output == "spline" else "ParametrizeConstAccel")
    if output == "spline":
        result = instance.compute_trajectory(0.0, 0.0)
        if result is None:
            raise RuntimeError(f"toppra found no parameterisation: {instance.problem_data.return_code}")
        cs = result.cspl                                   # scipy CubicSpline in time
        h = np.diff(cs.x)
        c = np.asarray(cs.c)                               # (4, n, N), highest power first
        positions = np.concatenate([c[3], cs(cs.x[-1])[None]], axis=0).T
        accelerations = np.concatenate([2.0 * c[1], (6.0 * c[0, -1] * h[-1] + 2.0 * c[1, -1])[None]], axis=0).T
        traj = Trajectory(np.asarray(cs.x, float), positions, accelerations, c.copy())
    else:
        instance.compute_parameterization(0.0, 0.0)
        traj = None
    data = instance.problem_data
    if data.return_code != toppra.algorithm.ParameterizationReturnCode.Ok:
        raise RuntimeError(f"toppra found no parameterisation: {data.return_code}")
    retimed = RetimedPath.from_grid(CubicSpline(s, W.T, bc_type=bc_type), data.gridpoints, data.sd_vec)
    # the grid holds the plan points' s; toppra's spline output passes the gridpoints at the same times
    plan_times = retimed.times[np.searchsorted(retimed.gridpoints, s)]
    return Timed(retimed if traj is None else traj, plan_times)
