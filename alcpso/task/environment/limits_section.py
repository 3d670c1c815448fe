"""The ``[limits]`` section: per-joint limits in degrees, or as the robot's URDF states them.

A URDF gives each movable joint ``<limit velocity="rad/s" effort="N m">``. With a URDF ``[robot]``,
``velocity_deg_s`` left out (or ``"urdf"``) is the chain's URDF velocities, in deg/s; ``torque_nm =
"urdf"`` is its efforts. Torque limits stay opt-in: they need the arm's inertias, which a kinematic
URDF (one made for drawing) does not have.
"""

from __future__ import annotations

import math
from typing import Any

from ...base.errors import InputError
from ...schema import MIN_TOTAL_TIME, Limits, Robot
from .values import need, number, vector

FROM_URDF = "urdf"
# The URDF attribute and the factor from its SI unit to the key's unit.
URDF_LIMITS = {"velocity_deg_s": ("velocity", 180.0 / math.pi), "torque_nm": ("effort", 1.0)}


def read_limits(where: str, t: dict[str, Any], joints: int, robot: Robot | None) -> Limits:
    """The validated section; every message names the file, the section and the key."""
    urdf = robot is not None and robot.model == "urdf"
    need(where, "limits", t, Limits, optional=("torque_nm",) + (("velocity_deg_s",) if urdf else ()))

    def per_joint(key: str) -> tuple[float, ...]:
        v = t.get(key, FROM_URDF)
        if v == FROM_URDF:
            if not urdf:
                raise InputError(f"{where}: [limits] {key} = \"urdf\" needs a [robot] with model = \"urdf\"")
            return from_urdf(where, robot, key)
        if isinstance(v, list):
            return vector(where, "limits", key, v, length=joints, positive=True)
        return (number(where, "limits", key, v, positive=True),) * joints

    torque = None
    if "torque_nm" in t:
        if not urdf:
            what = "a joint-space task" if robot is None else f"a {robot.model} arm"
            raise InputError(f"{where}: [limits] torque_nm needs a [robot] with inertias (model = \"urdf\"); "
                             f"{what} has none")
        torque = per_joint("torque_nm")
    return Limits(per_joint("velocity_deg_s"), per_joint("acceleration_deg_s2"), per_joint("jerk_deg_s3"),
                  total_time(where, t["total_time_s"]), torque)


def from_urdf(where: str, robot: Robot, key: str) -> tuple[float, ...]:
    """The chain's ``<limit>`` attribute of ``key``, base first, in the key's unit."""
    from ...models.urdf import read_urdf, urdf_chain

    attribute, factor = URDF_LIMITS.get(key, (None, None))
    if attribute is None:
        raise InputError(f"{where}: [limits] {key} cannot come from the URDF (it states velocity and effort "
                         "only); give it in [limits]")
    try:
        names = urdf_chain(robot.urdf, robot.base_link, robot.tip_link)
        joints = {j.get("name"): j for j in read_urdf(robot.urdf).root.findall("joint")}
    except ValueError as e:
        raise InputError(f"{where}: [robot] urdf: {e}") from None
    out = []
    for name in names:
        limit = joints[name].find("limit")
        text = None if limit is None else limit.get(attribute)
        try:
            value = float(text) if text is not None else math.nan
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            said = "no" if text is None else f"{attribute} = {text!r} in its"
            raise InputError(f"{where}: [limits] {key} from the URDF: joint {name!r} has {said} <limit "
                             f"{attribute}>, not a positive number; give {key} in [limits]")
        out.append(number(where, "limits", key, value * factor, positive=True))
    return tuple(out)


def total_time(where: str, value: Any) -> float:
    """T_m, at least MIN_TOTAL_TIME."""
    tm = number(where, "limits", "total_time_s", value, positive=True)
    if tm < MIN_TOTAL_TIME:
        raise InputError(f"{where}: [limits] total_time_s must be at least {MIN_TOTAL_TIME:g} s, got {tm:g}")
    return tm
