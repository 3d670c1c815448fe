"""The ``[limits]`` section: per-joint limits in degrees, or as the robot's own files state them.

A robot's limits come in SI units from two files: the URDF's ``<limit velocity="rad/s" effort="N m">``
per joint, and MoveIt's ``joint_limits.yaml`` (``max_velocity``, ``max_acceleration``, ``max_jerk``, each
with its ``has_*_limits`` switch), which ``[robot] joint_limits`` names. With a URDF ``[robot]``, a key
left out of ``[limits]`` (or given as ``"robot"``) is read from them: joint_limits.yaml where it has
the limit, else the URDF (velocity and effort only), converted exactly to the key's unit. Torque limits
stay opt-in (``torque_nm = "robot"``): they need the arm's inertias, which a kinematic URDF lacks. So
does ``torque_rate_nm_s``, which neither file states (a drive's datasheet does: Franka's 1000 N m/s).

Joint ranges (``position_deg``, a [lower, upper] pair per joint) come the same way: joint_limits.yaml's
``min_position`` / ``max_position`` where ``has_position_limits`` is true, else the URDF's revolute
``<limit lower upper>``; a continuous (or prismatic) joint is unbounded. A task without a URDF arm has
ranges only where ``[limits]`` gives them.
"""

from __future__ import annotations

import math
from typing import Any

from ...base.errors import InputError
from ...schema import MIN_TOTAL_TIME, Limits, Robot
from .values import need, number, vector

FROM_ROBOT = "robot"
DEG = 180.0 / math.pi
# Per key: MoveIt's name in joint_limits.yaml, the URDF's <limit> attribute, the factor from SI.
SOURCES = {"velocity_deg_s": ("velocity", "velocity", DEG), "acceleration_deg_s2": ("acceleration", None, DEG),
           "jerk_deg_s3": ("jerk", None, DEG), "torque_nm": ("effort", "effort", 1.0)}
MAX_YAML_JOINTS = 1000


def read_limits(where: str, t: dict[str, Any], joints: int, robot: Robot | None) -> Limits:
    """The validated section; every message names the file, the section and the key."""
    urdf = robot is not None and robot.model == "urdf"
    need(where, "limits", t, Limits, optional=("torque_nm", "position_deg", "torque_rate_nm_s")
         + (tuple(SOURCES) if urdf else ()))
    files: dict[str, Any] = {}

    def per_joint(key: str) -> tuple[float, ...]:
        v = t.get(key, FROM_ROBOT)
        if v == FROM_ROBOT:
            if not urdf:
                raise InputError(f"{where}: [limits] {key} = \"robot\" needs a [robot] with model = \"urdf\"")
            return from_robot(where, robot, key, files)
        if isinstance(v, list):
            return vector(where, "limits", key, v, length=joints, positive=True)
        return (number(where, "limits", key, v, positive=True),) * joints

    torque = rate = None
    for key in ("torque_nm", "torque_rate_nm_s"):
        if key in t and not urdf:
            what = "a joint-space task" if robot is None else f"a {robot.model} arm"
            raise InputError(f"{where}: [limits] {key} needs a [robot] with inertias (model = \"urdf\"); "
                             f"{what} has none")
    if "torque_nm" in t:
        torque = per_joint("torque_nm")
    if "torque_rate_nm_s" in t:
        if t["torque_rate_nm_s"] == FROM_ROBOT:
            raise InputError(f"{where}: [limits] torque_rate_nm_s: neither a URDF nor joint_limits.yaml states "
                             "it; give the drives' limit in N m/s (a number or one per joint)")
        rate = per_joint("torque_rate_nm_s")
    position = None
    if "position_deg" in t and t["position_deg"] != FROM_ROBOT:
        position = ranges(where, t["position_deg"], joints)
    elif urdf:
        position = robot_ranges(where, robot, files)
    elif "position_deg" in t:
        raise InputError(f"{where}: [limits] position_deg = \"robot\" needs a [robot] with model = \"urdf\"")
    return Limits(per_joint("velocity_deg_s"), per_joint("acceleration_deg_s2"), per_joint("jerk_deg_s3"),
                  total_time(where, t["total_time_s"]), torque, position, rate)


def ranges(where: str, value: Any, joints: int) -> tuple[tuple[float, float], ...]:
    """``position_deg``: one [lower, upper] pair per joint, lower < upper (a side may be +-inf)."""
    label = f"{where}: [limits] position_deg"
    if not isinstance(value, list) or len(value) != joints or not all(isinstance(v, list) and len(v) == 2
                                                                       for v in value):
        raise InputError(f"{label} must be {joints} pairs [lower, upper] in degrees, one per joint, or \"robot\"")
    out = []
    for j, pair in enumerate(value):
        if any(isinstance(x, bool) or not isinstance(x, (int, float)) or math.isnan(x) for x in pair):
            raise InputError(f"{label}: joint {j + 1} has {pair!r}, not two numbers")
        lo, hi = (float(x) for x in pair)
        if not lo < hi:
            raise InputError(f"{label}: joint {j + 1} has lower = {lo:g} not below upper = {hi:g}")
        out.append((lo, hi))
    return tuple(out)


def robot_ranges(where: str, robot: Robot, files: dict[str, Any]) -> tuple[tuple[float, float], ...]:
    """Each chain joint's range in degrees, from joint_limits.yaml or else the URDF (see the module)."""
    names, joints = _robot_files(where, robot, files)
    out = []
    for name in names:
        entry, joint = files["yaml"].get(name, {}), joints[name]
        limit = joint.find("limit")
        if entry.get("has_position_limits") is True and "min_position" in entry and "max_position" in entry:
            pair = (entry["min_position"], entry["max_position"])
            said = f"joint_limits.yaml's min/max_position of {name!r}"
        elif joint.get("type") == "revolute" and limit is not None:
            pair = (limit.get("lower", "0"), limit.get("upper", "0"))
            said = f"the URDF's <limit lower upper> of {name!r}"
        else:
            out.append((-math.inf, math.inf))
            continue
        try:
            lo, hi = (float(x) * DEG for x in pair if not isinstance(x, bool))
        except (TypeError, ValueError):
            lo = hi = math.nan
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InputError(f"{where}: [limits] position_deg from {said}: {pair[0]!r} to {pair[1]!r} rad is not a "
                             "range (lower below upper); give position_deg in [limits]")
        out.append((lo, hi))
    return tuple(out)


def _robot_files(where: str, robot: Robot, files: dict[str, Any]):
    """The chain's joint names and URDF joints, and joint_limits.yaml's table, each read once."""
    from ...models.urdf import read_urdf, urdf_chain

    if "urdf" not in files:
        try:
            names = urdf_chain(robot.urdf, robot.base_link, robot.tip_link)
            files["urdf"] = (names, {j.get("name"): j for j in read_urdf(robot.urdf).root.findall("joint")})
        except ValueError as e:
            raise InputError(f"{where}: [robot] urdf: {e}") from None
        files["yaml"] = read_joint_limits(f"{where}: [robot] joint_limits", robot.joint_limits) \
            if robot.joint_limits else {}
    return files["urdf"]


def from_robot(where: str, robot: Robot, key: str, files: dict[str, Any]) -> tuple[float, ...]:
    """``key`` per chain joint, base first, from joint_limits.yaml or else the URDF, in the key's unit."""
    names, joints = _robot_files(where, robot, files)
    moveit, attribute, factor = SOURCES[key]
    out = []
    for name in names:
        entry = files["yaml"].get(name, {})
        if entry.get(f"has_{moveit}_limits") is True and f"max_{moveit}" in entry:
            text, said = entry[f"max_{moveit}"], f"joint_limits.yaml's max_{moveit} of joint {name!r}"
        elif attribute is not None:
            limit = joints[name].find("limit")
            text = None if limit is None else limit.get(attribute)
            said = f"the URDF's <limit {attribute}> of joint {name!r}"
        elif not robot.joint_limits:
            raise InputError(f"{where}: [limits] missing key '{key}' (a URDF states velocity and effort only; "
                             "[robot] joint_limits may name MoveIt's joint_limits.yaml)")
        else:
            raise InputError(f"{where}: [limits] {key} is not given, and [robot] joint_limits has no "
                             f"has_{moveit}_limits: true with max_{moveit} for joint {name!r}; give it in [limits]")
        try:
            value = float(text) if text is not None and not isinstance(text, bool) else math.nan
        except (TypeError, ValueError):
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{where}: [limits] {key} from {said}: {text!r} is not a positive number; give "
                             f"{key} in [limits]")
        out.append(number(where, "limits", key, value * factor, positive=True))
    return tuple(out)


def read_joint_limits(where: str, path: str) -> dict[str, dict]:
    """MoveIt's joint_limits.yaml: ``joint_limits: {joint: {has_velocity_limits: true, max_velocity: ...}}``."""
    from ...base.inputs import read_bytes

    try:
        import yaml
    except ImportError:
        raise InputError(f"{where}: reading {path} needs PyYAML (pip install pyyaml)") from None
    data = read_bytes(path, f"{where} file")
    try:
        doc = yaml.load(data.decode("utf-8"), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise InputError(f"{where} {path}: is not YAML: {' '.join(str(e).split())}") from None
    table = doc.get("joint_limits") if isinstance(doc, dict) else None
    if not isinstance(table, dict) or len(table) > MAX_YAML_JOINTS \
            or not all(isinstance(v, dict) for v in table.values()):
        raise InputError(f"{where} {path}: has no 'joint_limits:' table of joints, each a table of has_*_limits "
                         "and max_* keys (MoveIt's joint_limits.yaml)")
    return {str(k): v for k, v in table.items()}


def total_time(where: str, value: Any) -> float:
    """T_m, at least MIN_TOTAL_TIME."""
    tm = number(where, "limits", "total_time_s", value, positive=True)
    if tm < MIN_TOTAL_TIME:
        raise InputError(f"{where}: [limits] total_time_s must be at least {MIN_TOTAL_TIME:g} s, got {tm:g}")
    return tm
