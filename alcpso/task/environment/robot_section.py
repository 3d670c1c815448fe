"""The ``[robot]`` section, and the ``[ik]`` settings fitted to the robot it names.

What depends on the arm: a URDF file is opened to count the joints of its chain, and the [ik] weights
and task rows are sized by the arm's joints and the dimension of its tip.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path as FilePath
from typing import Any

from ...base.errors import InputError
from ...models.urdf import read_urdf, urdf_chain
from ...schema import IKSettings, Robot
from .values import number, variant, vector

ORIENTATION_WEIGHT = 1e6        # default task weight of an orientation row, mm²/rad²
MAX_GRAVITY_M_S2 = 100.0        # ten g: more is a typo (or mm/s²)
MAX_PAYLOAD_KG = 1e4            # the largest industrial arms carry about 2.3 t
MAX_PAYLOAD_OFFSET_MM = 1e4

_MODELS = {"planar": ("link_lengths_mm", "start_deg"), "dh": ("dh", "start_deg"),
           "urdf": ("urdf", "base_link", "tip_link", "start_deg", "gravity_m_s2", "payload_kg", "payload_com_mm",
                    "joint_limits")}
_DYNAMICS = ("gravity_m_s2", "payload_kg", "payload_com_mm")     # optional: a URDF arm's inertias carry them


def robot(where: str, t: dict[str, Any], folder: FilePath) -> Robot:
    """The [robot] table ``t`` read; a URDF file is found relative to ``folder`` (the environment's)."""
    model = variant(where, "robot", t, "model", "planar", _MODELS, optional=_DYNAMICS + ("joint_limits",))
    if model == "planar":
        lengths = vector(where, "robot", "link_lengths_mm", t["link_lengths_mm"], positive=True)
        start = vector(where, "robot", "start_deg", t["start_deg"], length=len(lengths))
        return Robot(lengths, start)
    if model == "dh":
        rows = t["dh"]
        if not isinstance(rows, list) or not rows or not all(isinstance(r, list) for r in rows):
            raise InputError(f"{where}: [robot] dh must be a list of rows [a_mm, alpha_deg, d_mm, "
                             "theta_offset_deg], one per revolute joint")
        dh = []
        for i, row in enumerate(rows):
            if len(row) != 4:
                raise InputError(f"{where}: [robot] dh row {i + 1} has {len(row)} values; a row is "
                                 "[a_mm, alpha_deg, d_mm, theta_offset_deg]")
            dh.append(vector(where, "robot", f"dh[{i}]", row))
        start = vector(where, "robot", "start_deg", t["start_deg"], length=len(dh))
        return Robot((), start, model="dh", dh=tuple(dh))
    for key in ("urdf", "base_link", "tip_link"):
        if not isinstance(t[key], str) or not t[key]:
            raise InputError(f"{where}: [robot] {key} must be a non-empty string, got {t[key]!r}")
    urdf = (folder / t["urdf"]).resolve()
    try:
        chain = urdf_chain(urdf, t["base_link"], t["tip_link"])
    except ValueError as e:
        raise InputError(f"{where}: [robot] urdf: {e}") from None
    start = vector(where, "robot", "start_deg", t["start_deg"], length=len(chain))
    extra: dict[str, Any] = {}
    if "gravity_m_s2" in t:
        extra["gravity_m_s2"] = vector(where, "robot", "gravity_m_s2", t["gravity_m_s2"], length=3)
        if math.hypot(*extra["gravity_m_s2"]) > MAX_GRAVITY_M_S2:
            raise InputError(f"{where}: [robot] gravity_m_s2 has magnitude {math.hypot(*extra['gravity_m_s2']):g} "
                             f"m/s², more than {MAX_GRAVITY_M_S2:g} (ten g); Earth's is 9.81")
    if "payload_kg" in t:
        extra["payload_kg"] = number(where, "robot", "payload_kg", t["payload_kg"], nonnegative=True)
        if extra["payload_kg"] > MAX_PAYLOAD_KG:
            raise InputError(f"{where}: [robot] payload_kg must be at most {MAX_PAYLOAD_KG:g} kg, "
                             f"got {extra['payload_kg']:g}")
    if "payload_com_mm" in t:
        if "payload_kg" not in t:
            raise InputError(f"{where}: [robot] payload_com_mm places a payload; give its mass, payload_kg, too")
        extra["payload_com_mm"] = vector(where, "robot", "payload_com_mm", t["payload_com_mm"], length=3)
        if max(map(abs, extra["payload_com_mm"])) > MAX_PAYLOAD_OFFSET_MM:
            raise InputError(f"{where}: [robot] payload_com_mm must be within {MAX_PAYLOAD_OFFSET_MM:g} mm of "
                             f"the tip, got {list(extra['payload_com_mm'])}")
    if "joint_limits" in t:                 # read with [limits], for the keys that section leaves out
        if not isinstance(t["joint_limits"], str) or not t["joint_limits"]:
            raise InputError(f"{where}: [robot] joint_limits must be the name of MoveIt's joint_limits.yaml, "
                             f"got {t['joint_limits']!r}")
        extra["joint_limits"] = str((folder / t["joint_limits"]).resolve())
    dynamics = {k: v for k, v in extra.items() if k in _DYNAMICS}
    if dynamics and not any(link.find("inertial") is not None for link in read_urdf(urdf).root.findall("link")):
        key = next(k for k in _DYNAMICS if k in t)
        raise InputError(f"{where}: [robot] {key} is for the torques of an arm with inertias, and "
                         f"{urdf.name} has no <inertial>: remove {key}, or use a URDF with inertias")
    return Robot((), start, model="urdf", urdf=str(urdf), base_link=t["base_link"], tip_link=t["tip_link"],
                 **extra)


def fit_ik(where: str, ik: IKSettings, own: dict[str, Any], robot: Robot | None) -> IKSettings:
    """The [ik] settings checked against the robot. A key this file does not set (``own``: the file's
    own [ik] table) falls back to the embedded default when that fits the robot, else to ones
    (weights) or no additional task row; the additional task is the planar paper's, so a spatial arm
    has none unless its file gives one."""
    if robot is None:
        return ik
    n = robot.joints
    changes: dict[str, Any] = {}
    extra = ik.additional_task
    if "additional_task" not in own and (robot.model != "planar" or len(extra) != n):
        extra = changes["additional_task"] = ()
    if extra and len(extra) != n:
        raise InputError(f"{where}: [ik] additional_task needs {n} values (one per joint) or [] for none, "
                         f"got {len(extra)}")
    if ik.task == "pose":
        if own.get("additional_task"):       # it was dropped without a word
            raise InputError(f"{where}: [ik] additional_task is a row of task = \"position\"; with task = "
                             "\"pose\" the orientation rows take its place and it would not be used: remove it, "
                             "or use task = \"position\"")
        extra = ()
        rows = robot.dimension + (1 if robot.dimension == 2 else 3)
        what = "x, y and the orientation" if robot.dimension == 2 else "x, y, z and 3 of orientation"
    else:
        rows = robot.dimension + (1 if extra else 0)
        what = ("x, y" if robot.dimension == 2 else "x, y, z") + (", additional task" if extra else "")
    # Orientation rows weigh (1000 mm)² by default: the damping λ² W⁻¹ would otherwise let the
    # orientation (radians, J ~ 1) drift as it lets the paper's additional task drift; so weighted, a
    # turn of the tool counts as the displacement it makes 1 m away.
    fallback = {"joint_weights": (1.0,) * n,
                "task_weights": (1.0,) * robot.dimension + (ORIENTATION_WEIGHT if ik.task == "pose" else 1.0,)
                * (rows - robot.dimension)}
    for key, size, label in (("joint_weights", n, "one per joint"), ("task_weights", rows, what)):
        if len(getattr(ik, key)) != size or (key == "task_weights" and key not in own and ik.task == "pose"):
            if key in own:
                raise InputError(f"{where}: [ik] {key} needs {size} values ({label}), "
                                 f"got {len(getattr(ik, key))}")
            changes[key] = fallback[key]
    for key in ("joint_weights", "task_weights"):
        if any(v <= 0 for v in changes.get(key, getattr(ik, key))):
            raise InputError(f"{where}: [ik] {key} must be > 0 (they are inverted)")
    return replace(ik, **changes) if changes else ik
