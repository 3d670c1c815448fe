"""A planner's joint path, the usual input of a time parameterisation: waypoints with joint names, in radians.

Two forms are read: a CSV whose header names the joints and whose rows are waypoints (radians), and a
``trajectory_msgs/JointTrajectory`` as YAML, as ``ros2 topic echo`` prints it (its points' positions;
their times, if any, are ignored: giving them is the retiming's job). A JointTrajectory's first and last
points may also give ``velocities`` and ``accelerations`` (rad/s, rad/s²): the state the robot is in when
the plan starts (a robot already moving) and the one it must end in; left out, empty or zero, at rest.
Both forms are read with the input cap of every file, and every value must be a finite number.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

import numpy as np

from ..base.errors import InputError
from ..base.inputs import read_bytes

MAX_WAYPOINTS = 100_000


ENDS = (("start", 0, "velocities"), ("start", 0, "accelerations"), ("end", -1, "velocities"),
        ("end", -1, "accelerations"))


@dataclass(frozen=True)
class JointPath:
    """Joint names, base first, the waypoints (points, joints) in radians, and the start and end states:
    (v0, a0, v1, a1), each (joints,) in rad/s and rad/s² or None at rest."""

    names: tuple[str, ...]
    positions: np.ndarray
    ends: tuple = (None, None, None, None)


def read(path, what: str = "--path") -> JointPath:
    r"""The joint path in ``path`` (.csv, or .yaml / .yml holding a JointTrajectory); InputError naming ``what``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "p.csv"
    >>> _ = f.write_text("j1,j2\n0,0\n0.5,-0.25\n")
    >>> p = read(f)
    >>> p.names, p.positions.tolist()
    (('j1', 'j2'), [[0.0, 0.0], [0.5, -0.25]])
    """
    name = str(path)
    data = read_bytes(path, f"{what} file")
    try:
        text = data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as e:
        raise InputError(f"{what} {name}: not UTF-8 text (byte {e.start})") from None
    states = [None] * len(ENDS)
    if name.lower().endswith((".yaml", ".yml")):
        names, rows, states = _from_yaml(text, f"{what} {name}")
    elif name.lower().endswith(".csv"):
        names, rows = _from_csv(text, f"{what} {name}")
    else:
        raise InputError(f"{what} {name}: give a .csv (joint names, then a waypoint a row, radians) or a .yaml "
                         "(a trajectory_msgs/JointTrajectory)")
    where = f"{what} {name}"
    if len(set(names)) != len(names) or not all(names):
        raise InputError(f"{where}: the joint names must be distinct and non-empty, got {list(names)}")
    if not 2 <= len(rows) <= MAX_WAYPOINTS:
        raise InputError(f"{where}: {len(rows)} waypoints; a path needs 2 to {MAX_WAYPOINTS}")
    q = np.empty((len(rows), len(names)))
    for k, row in enumerate(rows):
        if len(row) != len(names):
            raise InputError(f"{where}: waypoint {k + 1} has {len(row)} values for {len(names)} joints")
        for j, v in enumerate(row):
            x = _finite(v)
            if not math.isfinite(x):
                raise InputError(f"{where}: waypoint {k + 1}, joint {names[j]!r}: {v!r} is not a finite number")
            q[k, j] = x
    ends = []
    for (side, _k, key), values in zip(ENDS, states):
        if values is None or values == []:
            ends.append(None)
            continue
        label = f"{where}: the {side} point's {key}"
        if not isinstance(values, list) or len(values) != len(names):
            raise InputError(f"{label} must be {len(names)} numbers, one per joint (or left out: at rest)")
        x = np.array([_finite(v) for v in values])
        if not np.all(np.isfinite(x)):
            j = int(np.argmin(np.isfinite(x)))
            raise InputError(f"{label}: joint {names[j]!r}: {values[j]!r} is not a finite number")
        ends.append(x if np.any(x != 0.0) else None)
    return JointPath(tuple(names), q, tuple(ends))


def _finite(v) -> float:
    try:
        return float(v) if not isinstance(v, bool) else math.nan
    except (TypeError, ValueError):
        return math.nan


def _from_csv(text: str, where: str):
    rows = [r for r in csv.reader(io.StringIO(text)) if r and any(cell.strip() for cell in r)]
    if not rows:
        raise InputError(f"{where}: empty; the first row names the joints")
    return [c.strip() for c in rows[0]], [[c.strip() for c in r] for r in rows[1:]]


def _from_yaml(text: str, where: str):
    import yaml

    try:
        loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)      # libyaml's, where PyYAML has it: 10x
        doc = next(iter(yaml.load_all(text, Loader=loader)), None)
    except yaml.YAMLError as e:
        raise InputError(f"{where}: not YAML ({' '.join(str(e).split())})") from None
    names = doc.get("joint_names") if isinstance(doc, dict) else None
    points = doc.get("points") if isinstance(doc, dict) else None
    if not isinstance(names, list) or not isinstance(points, list) \
            or not all(isinstance(p, dict) and isinstance(p.get("positions"), list) for p in points):
        raise InputError(f"{where}: not a JointTrajectory (joint_names, and points with positions)")
    states = [points[k].get(key) if points else None for _, k, key in ENDS]
    return [str(n) for n in names], [p["positions"] for p in points], states
