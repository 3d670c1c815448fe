"""A URDF arm's joint ranges (``<limit lower upper>``) against a planned trajectory, sampled at 1 kHz.

The solvers do not hold the ranges yet (they are not a limit family), so a plan may leave them while
every limit it knows is met; this check keeps such a plan from being called feasible without a word:
``alcpso solve`` and ``retime`` report the worst excursion and exit 3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RATE_HZ = 1000.0
SLACK_DEG = 1e-9           # rounding of the degrees a URDF's radians become


@dataclass(frozen=True)
class RangeCheck:
    """The worst excursion outside a joint's range: how far (deg, 0 when within), which joint, when, where."""

    outside_deg: float
    joint: str
    t_s: float
    q_deg: float
    lower_deg: float
    upper_deg: float

    @property
    def met(self) -> bool:
        return self.outside_deg <= SLACK_DEG

    def line(self) -> str:
        """One line for stderr."""
        return (f"joint {self.joint!r} reaches {self.q_deg:.4g} deg at t = {self.t_s:.4g} s, outside its URDF range "
                f"[{self.lower_deg:.4g}, {self.upper_deg:.4g}] deg (by {self.outside_deg:.3g} deg); joint ranges are "
                "not yet limits the solvers hold, so this plan cannot run on the robot")


def ranges_deg(robot) -> tuple[list[str], np.ndarray] | None:
    """The chain's joint names and ranges (N, 2) in degrees (±inf for a continuous joint), or None when
    the arm is not a URDF arm."""
    if robot is None or robot.model != "urdf":
        return None
    from ..models.urdf import read_urdf, urdf_chain

    names = urdf_chain(robot.urdf, robot.base_link, robot.tip_link)
    joints = {j.get("name"): j for j in read_urdf(robot.urdf).root.findall("joint")}
    out = np.full((len(names), 2), [-np.inf, np.inf])
    for k, name in enumerate(names):
        joint, limit = joints[name], joints[name].find("limit")
        if joint.get("type") == "revolute" and limit is not None:       # read_urdf checked both are numbers
            out[k] = np.rad2deg([float(limit.get("lower", "0")), float(limit.get("upper", "0"))])
    return names, out


def check(trajectory, robot, rate_hz: float = RATE_HZ) -> RangeCheck | None:
    """The worst excursion of ``trajectory`` (degrees) outside ``robot``'s URDF ranges; None without ranges.

    Examples
    --------
    >>> from alcpso.task import environment, problem
    >>> env = environment.load()                       # the paper's planar arm: no ranges to check
    >>> prob = problem.TimeJerkProblem.from_environment(env)
    >>> check(prob.trajectory(prob.uniform_start()), env.robot) is None
    True
    """
    found = ranges_deg(robot)
    if found is None:
        return None
    names, bounds = found
    times, samples = trajectory.sample(rate_hz)
    q = samples["position"]
    over = np.maximum(q - bounds[:, 1], bounds[:, 0] - q)                  # (T, N), > 0 outside
    k, j = np.unravel_index(int(np.argmax(over)), over.shape)
    return RangeCheck(max(float(over[k, j]), 0.0), names[j], float(times[k]), float(q[k, j]),
                      float(bounds[j, 0]), float(bounds[j, 1]))
