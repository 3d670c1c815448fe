"""``units = "si"`` at the top of a task file: its task sections in radians, metres and seconds.

The package works in degrees, millimetres and seconds. A file that says ``units = "si"`` names every angle,
angular rate and length of its task sections ([robot], [path], [waypoints], [limits]) in SI instead:
``velocity_rad_s`` for ``velocity_deg_s``, ``jerk_rad_s3``, ``position_rad``, ``start_rad``, ``joints_rad``,
``center_m``, ``radius_m``, ``points_m``, ``deviation_m`` and so on (the key's unit suffix in SI), ``dh`` rows
as [a_m, alpha_rad, d_m, theta_offset_rad], and an explicit ``[objective] alpha`` in s^5/rad^2. They are
converted here, once, when the file is read (``from_si``); the limits a URDF or joint_limits.yaml states
are SI anyway. A file is in one system: a degree or millimetre key in an SI file, or an SI key in a file
without ``units = "si"``, is refused naming it. The settings sections ([ik] and the solvers') stay in the
package's units; results are in degrees, millimetres and seconds and say so (``--json``'s ``units``), the
ROS outputs in SI.
"""

from __future__ import annotations

import math
from typing import Any

from ...base.errors import InputError

SI = "si"
DEG = 180.0 / math.pi
TASK_SECTIONS = ("robot", "path", "waypoints", "limits")
# An SI key's suffix, the package's suffix it becomes, and the factor from SI (longest suffix first).
SUFFIXES = (("_rad_s3", "_deg_s3", DEG), ("_rad_s2", "_deg_s2", DEG), ("_rad_s", "_deg_s", DEG),
            ("_rad", "_deg", DEG), ("_m", "_mm", 1000.0))
DH_FACTORS = (1000.0, DEG, 1000.0, DEG)          # a, alpha, d, theta offset


def system(where: str, raw: dict[str, Any]) -> str:
    """The file's system: ``"si"``, or ``"deg_mm"`` (the default), from its top-level ``units``."""
    units = raw.get("units", "deg_mm")
    if units not in (SI, "deg_mm"):
        raise InputError(f"{where}: units must be \"si\" (radians, metres) or \"deg_mm\" (degrees, millimetres, "
                         f"the default), got {units!r}")
    return units


def from_si(where: str, raw: dict[str, Any]) -> dict[str, Any]:
    """The document with its task sections in the package's units (a copy; the input is not changed),
    and every key checked to be of the file's one system."""
    units = system(where, raw)
    out = {k: v for k, v in raw.items() if k != "units"}
    for section in TASK_SECTIONS:
        table = out.get(section)
        if not isinstance(table, dict):
            continue
        converted = {}
        for key, value in table.items():
            si = _si_rule(key)
            if units != SI:
                if si is not None:
                    raise InputError(f"{where}: [{section}] {key} is an SI key; add units = \"si\" at the top of "
                                     f"the file (then every angle and length of the task is SI), or give "
                                     f"{key[:-len(si[0])] + si[1]}")
                converted[key] = value
                continue
            if si is None and _package_rule(key) is not None:
                raise InputError(f"{where}: [{section}] {key} is in degrees or millimetres, and the file says "
                                 f"units = \"si\": give {key[:-len(_package_rule(key)[1])] + _package_rule(key)[0]}")
            if si is not None:
                converted[key[:-len(si[0])] + si[1]] = _scaled(value, si[2])
            elif section == "robot" and key == "dh":
                converted[key] = [_row(where, row) for row in value] if isinstance(value, list) else value
            else:
                converted[key] = value
        out[section] = converted
    objective = out.get("objective")
    if units == SI and isinstance(objective, dict) and isinstance(objective.get("alpha"), (int, float)) \
            and not isinstance(objective.get("alpha"), bool):
        out["objective"] = {**objective, "alpha": objective["alpha"] / (DEG * DEG)}   # s^5/rad^2 -> s^5/deg^2
    return out


def _si_rule(key: str):
    return next((rule for rule in SUFFIXES if key.endswith(rule[0])), None)


def _package_rule(key: str):
    return next((rule for rule in SUFFIXES if key.endswith(rule[1])), None)


def _scaled(value, factor: float):
    """Numbers (in lists, at any depth) times ``factor``; anything else (``"robot"``, a mistake) as it is,
    for the section's own checks to name."""
    if isinstance(value, bool) or isinstance(value, str):
        return value
    if isinstance(value, (int, float)):
        return value * factor
    if isinstance(value, list):
        return [_scaled(v, factor) for v in value]
    return value


def _row(where: str, row):
    if not isinstance(row, list) or len(row) != len(DH_FACTORS):
        return row                          # the [robot] reader says what a dh row must be
    return [_scaled(v, f) for v, f in zip(row, DH_FACTORS)]
