"""A planned trajectory as ``trajectory_msgs/JointTrajectory``, which a joint trajectory controller plays.

Why points at the knots, and only there: ros2_controllers' JointTrajectoryController, given positions,
velocities and accelerations at both ends of a segment, interpolates it by the quintic that matches
them. Our trajectory is a cubic between two knots (the two virtual knots included), and a cubic is
its own quintic fit: with a point at every knot holding the spline's q, q̇ and q̈ there, the
controller plays the planned trajectory itself, not an approximation of it. ``time_from_start`` keeps
nanoseconds: each point is the spline's state at its knot's time rounded so, which moves a segment's
end up to half a nanosecond into the next cubic; the played acceleration there differs by the jerk
step times 0.5 ns (about 1e-8 rad/s² on the UR5), positions and velocities by less than 1e-9.
Values are SI: radians, rad/s, rad/s² and, when the arm's dynamics are known, the joint torques as
``effort`` (N m). tests/test_ros.py interpolates the file quintically and compares it with the plan
at 1 kHz.
"""

from __future__ import annotations

import math

import numpy as np

from ..base.outputs import write_text

SUFFIXES = (".yaml", ".yml")


def message(trajectory, joint_names, dynamics=None) -> dict:
    """The ``JointTrajectory`` of ``trajectory`` (degrees) as a dict of the message's fields.

    Parameters
    ----------
    trajectory : alcpso.models.trajectory.Trajectory
    joint_names : sequence of str
        One per joint, base first (a URDF arm's ``joint_names``).
    dynamics : alcpso.models.dynamics.ArmDynamics, optional
        Adds each point's joint torques as ``effort``.

    Returns
    -------
    dict
        ``header``, ``joint_names`` and ``points`` (``positions``, ``velocities``, ``accelerations``,
        ``effort``, ``time_from_start`` with ``sec`` and ``nanosec``), as the message has them.

    Examples
    --------
    >>> from alcpso.task import environment, problem
    >>> prob = problem.TimeJerkProblem.from_environment(environment.load())
    >>> m = message(prob.trajectory(prob.uniform_start()), ["q1", "q2", "q3"])
    >>> len(m["points"]), m["points"][-1]["time_from_start"]
    (9, {'sec': 60, 'nanosec': 0})
    """
    names = [str(n) for n in joint_names]
    if len(names) != trajectory.joints:
        raise ValueError(f"{len(names)} joint names for a trajectory of {trajectory.joints} joints")
    stamps = [_duration(time) for time in np.asarray(trajectory.knot_times, dtype=float)]
    t = np.array([d["sec"] + 1e-9 * d["nanosec"] for d in stamps])      # where the controller puts them
    q, v, a = (np.deg2rad(trajectory(t, order)) for order in (0, 1, 2))
    tau = dynamics.torques(*(trajectory(t, order) for order in (0, 1, 2))) if dynamics is not None else None
    points = []
    for k, stamp in enumerate(stamps):
        point = {"positions": q[k].tolist(), "velocities": v[k].tolist(), "accelerations": a[k].tolist(),
                 "effort": [] if tau is None else tau[k].tolist(), "time_from_start": stamp}
        points.append(point)
    return {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}, "joint_names": names, "points": points}


def _duration(seconds: float) -> dict:
    """builtin_interfaces/Duration: whole seconds and nanoseconds, the nanoseconds rounded."""
    sec = math.floor(seconds)
    nanosec = round((seconds - sec) * 1e9)
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return {"sec": int(sec), "nanosec": int(nanosec)}


def _number(x) -> str:
    """A YAML number every reader takes for one: a float keeps a point before its exponent (YAML 1.1
    reads 1e-05 as text), with the digits that give back the same double."""
    if isinstance(x, int):
        return str(x)
    text = repr(float(x))
    mantissa, e, exponent = text.partition("e")
    if e and "." not in mantissa:
        text = f"{mantissa}.0e{exponent}"
    return text


def to_yaml(msg: dict) -> str:
    """The message as ``ros2 topic echo`` prints it (block style), followed by its ``---``."""
    lines = ["header:", "  stamp:", f"    sec: {msg['header']['stamp']['sec']}",
             f"    nanosec: {msg['header']['stamp']['nanosec']}", "  frame_id: ''", "joint_names:"]
    lines += [f"- {name}" for name in msg["joint_names"]]
    lines.append("points:" if msg["points"] else "points: []")
    for point in msg["points"]:
        first = True
        for key in ("positions", "velocities", "accelerations", "effort"):
            lead = "- " if first else "  "
            first = False
            values = point[key]
            if not values:
                lines.append(f"{lead}{key}: []")
                continue
            lines.append(f"{lead}{key}:")
            lines += [f"  - {_number(x)}" for x in values]
        lines += ["  time_from_start:", f"    sec: {point['time_from_start']['sec']}",
                  f"    nanosec: {point['time_from_start']['nanosec']}"]
    return "\n".join(lines) + "\n---\n"


def write(target, trajectory, joint_names, dynamics=None):
    """Write the trajectory's ``JointTrajectory`` whole to ``target`` (a path or an ``outputs.Target``)."""
    return write_text(target, to_yaml(message(trajectory, joint_names, dynamics)))
