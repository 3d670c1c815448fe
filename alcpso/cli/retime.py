"""``alcpso retime``: time-parameterise a planner's joint path on a URDF arm, with bounded jerk.

The path (a CSV with joint names, or a ``trajectory_msgs/JointTrajectory`` YAML; radians) becomes a
task of the table kind: its waypoints are the plan points, the URDF's chain through those joints is
the robot, and the limits are the robot's own: MoveIt's joint_limits.yaml (``--joint-limits``) for
velocity, acceleration and jerk, the URDF's ``<limit velocity>`` where the file has no velocity. Then it
is ``solve`` with every output of that command (``--json``, ``--csv``, ``--trajectory-out``, ``--rrd``).
A JointTrajectory whose first (or last) point gives velocities and accelerations starts (or ends) the
plan in that state, held exactly: the retiming of a path from a robot that is already moving.

T_m, the cap on the total time, is ``--max-time``, else twice the time at which equally spaced knots
first meet every limit: at K_T = 1 (the default, minimum time) it only has to let the uniform start be
feasible; with K_T < 1 the trade-off runs up to it, so give it then.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..base.errors import InputError
from ..ros.joint_path import ENDS
from . import solve
from .common import add_objective, plain_float, plain_int

KINDS_NEEDED = ("acceleration", "jerk")     # what a URDF does not state, and a jerk-bounded timing needs


def add_parser(sub) -> None:
    """The ``retime`` subcommand and its flags."""
    from ..solvers import DEFAULT_METHOD, METHODS

    p = sub.add_parser("retime", help="time-parameterise a joint path (CSV or JointTrajectory YAML, radians) "
                       "on a URDF arm, within velocity, acceleration and jerk limits")
    p.add_argument("--path", required=True, metavar="PATH.csv|PATH.yaml",
                   help="the joint path: a CSV (header: joint names; a waypoint a row) or a JointTrajectory")
    p.add_argument("--urdf", required=True, metavar="ROBOT.urdf", help="the arm; the path's joints are a chain of it")
    p.add_argument("--joint-limits", metavar="joint_limits.yaml",
                   help="MoveIt's joint_limits.yaml: max_velocity, max_acceleration, max_jerk (has_*_limits)")
    p.add_argument("--max-time", type=plain_float, metavar="S", help="T_m, the cap on the total time")
    p.add_argument("--method", choices=METHODS, default=DEFAULT_METHOD, help=f"default: {DEFAULT_METHOD}")
    p.add_argument("--seed", type=plain_int, help="seed of every random choice")
    p.add_argument("--json", action="store_true", help="print JSON instead of a summary")
    p.add_argument("--csv", metavar="OUT", help="write the sampled trajectory: t, then per joint "
                   "q_<joint>, v_<joint>, a_<joint>, jerk_<joint> ('-': standard output)")
    p.add_argument("--rrd", metavar="OUT", help="write a rerun recording of the trajectory and the arm")
    p.add_argument("--trajectory-out", metavar="OUT.yaml|OUT.mcap",
                   help="write the timed path as a JointTrajectory (YAML, or a ROS 2 bag for ros2 bag play)")
    p.add_argument("--rate", type=plain_float, metavar="HZ", help="sampling rate of --csv and --rrd (default 100 Hz)")
    add_objective(p)
    p.set_defaults(func=run, env=None, deviation_mm=None)


def run(args) -> int:
    """``alcpso retime``: the path as a task, then ``solve`` on it."""
    return solve.run(args, task(args))


REST = 1e-6      # a state within this fraction of its joint's limit is at rest (see moving)


def moving(args, path, limits) -> dict:
    """The [waypoints] end-state keys (degrees) of a path whose first or last point is moving, each rate
    checked against its joint's limit and said in the path's own terms. A state within REST of every
    limit is at rest: a JointTrajectory written at nanosecond-rounded times (ours too) carries 1e-16 rad/s
    and 3e-9 rad/s^2 at its resting ends, and a plan from rest differs from one from there by as little."""
    keys = ("start_velocity_deg_s", "start_acceleration_deg_s2", "end_velocity_deg_s", "end_acceleration_deg_s2")
    out = {}
    for (side, _k, what), key, x, bound in zip(ENDS, keys, path.ends,
                                              (limits.velocity_deg_s, limits.acceleration_deg_s2) * 2):
        if x is None:
            continue
        x_deg, bound = np.degrees(x), np.asarray(bound, float)
        over = np.abs(x_deg) > bound
        if over.any():
            j = int(np.argmax(over))
            raise InputError(f"--path {args.path}: the {side} point's {what} of joint {path.names[j]!r}, "
                             f"{x[j]:g}, is beyond its limit {math.radians(bound[j]):g} (SI): no plan can "
                             f"{side} so")
        if (np.abs(x_deg) > REST * bound).any():
            out[key] = x_deg.tolist()
    return out


def task(args):
    """The Environment of the path, the URDF and the joint limits, checked under the command's flags."""
    from ..models.urdf import read_urdf, urdf_chain
    from ..ros.joint_path import read
    from ..task import environment
    from ..task.environment.limits_section import read_joint_limits

    path = read(args.path)
    urdf = Path(args.urdf)
    try:
        root = read_urdf(urdf).root
    except ValueError as e:
        raise InputError(f"--urdf {args.urdf}: {e}") from None
    joints = {j.get("name"): j for j in root.findall("joint")}
    unknown = [n for n in path.names if n not in joints]
    if unknown:
        raise InputError(f"--path {args.path}: joint {unknown[0]!r} is not a joint of {urdf.name}")
    base = joints[path.names[0]].find("parent").get("link")
    tip = joints[path.names[-1]].find("child").get("link")
    try:
        chain = urdf_chain(urdf, base, tip)
    except ValueError as e:
        chain = f"none: {e}"
    if tuple(chain) != path.names:
        raise InputError(f"--path {args.path}: its joints {list(path.names)} are not, in order, the movable "
                         f"joints of {urdf.name}'s chain from {base!r} to {tip!r} (the chain there: {chain})")
    if args.joint_limits is None:
        raise InputError("--joint-limits is needed: a URDF states velocity and effort only, and a jerk-bounded "
                         "timing needs acceleration and jerk limits (MoveIt's joint_limits.yaml)")
    table = read_joint_limits("--joint-limits", args.joint_limits)
    for name in chain:
        for kind in KINDS_NEEDED:
            entry = table.get(name, {})
            if entry.get(f"has_{kind}_limits") is not True or f"max_{kind}" not in entry:
                raise InputError(f"--joint-limits {args.joint_limits}: joint {name!r} has no has_{kind}_limits: "
                                 f"true with max_{kind}; a jerk-bounded timing needs both acceleration and jerk")
    deg = [[math.degrees(v) for v in column] for column in path.positions.T]
    raw = {"robot": {"model": "urdf", "urdf": str(urdf.resolve()), "base_link": base, "tip_link": tip,
                     "start_deg": [column[0] for column in deg],
                     "joint_limits": str(Path(args.joint_limits).resolve())},
           "waypoints": {"source": "table", "joints_deg": deg},
           "limits": {"total_time_s": 1.0},
           "objective": {"alpha": "auto", "k_t": [1.0]}}
    where = f"alcpso retime --path {args.path}"
    if args.max_time is not None:
        if not (math.isfinite(args.max_time) and args.max_time > 0):
            raise InputError(f"--max-time must be a positive number of seconds, got {args.max_time:g}")
        raw["limits"]["total_time_s"] = args.max_time
    env = environment.from_dict(raw, source=where)
    states = moving(args, path, env.limits)
    if states:
        raw["waypoints"].update(states)
        env = environment.from_dict(raw, source=where)
    if args.max_time is not None:
        return env
    from ..solvers.space import scale_range
    from ..task.problem import TimeJerkProblem

    probe = TimeJerkProblem.from_environment(env)
    c = float(scale_range(probe, probe.uniform_start()[None, :])[0][0])   # uniform knots sum to 1 s here
    raw["limits"]["total_time_s"] = max(2.0 * c, 1e-3)
    return environment.from_dict(raw, source=where)
