"""A sampled trajectory, as a controller reads it: the check of every sample against every limit,
and the file of samples (``alcpso solve --csv``).

Anything with ``sample(rate_hz)`` is checked the same way: our :class:`alcpso.models.trajectory.Trajectory`
and the peers' trajectories of :mod:`alcpso.peers.controllers`, all sampled on the one grid of
:func:`alcpso.models.trajectory.sample_times`.
"""

from __future__ import annotations

import csv
import io
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..base.errors import InputError
from ..base.outputs import atomic_path

if TYPE_CHECKING:
    from ..schema import Limits

KINDS = ("velocity", "acceleration", "jerk")
UNITS = {"velocity": "deg/s", "acceleration": "deg/s^2", "jerk": "deg/s^3"}


def limit_arrays(limits: Limits) -> dict[str, np.ndarray]:
    """kind (``KINDS``) -> (joints,) limit, so a check can loop over the kinds."""
    return {"velocity": np.asarray(limits.velocity_deg_s, float),
            "acceleration": np.asarray(limits.acceleration_deg_s2, float),
            "jerk": np.asarray(limits.jerk_deg_s3, float)}


@dataclass(frozen=True)
class LimitCheck:
    """Peaks of |v|, |a| and |jerk| per joint over a sampled trajectory, and their ratios to the limits.

    Attributes
    ----------
    rate_hz : float
        The median sampling rate (infinity for one sample).
    samples : int
        How many samples were checked.
    peak : dict
        kind (``KINDS``) -> (joints,) the largest magnitude sampled.
    ratio : dict
        kind -> (joints,) ``peak`` over its limit: above 1 is over the limit.
    """

    rate_hz: float
    samples: int
    peak: dict[str, np.ndarray]     # kind -> (joints,)
    ratio: dict[str, np.ndarray]    # kind -> (joints,) peak / limit

    @property
    def worst_ratio(self) -> float:
        return float(max(r.max() for r in self.ratio.values()))

    @property
    def worst(self) -> str:
        """The limit closest to (or furthest over) its bound, e.g. ``jerk[q2]``."""
        kind = max(self.ratio, key=lambda k: self.ratio[k].max())
        return f"{kind}[q{int(np.argmax(self.ratio[kind])) + 1}]"

    def exceeded(self, tolerance: float = 0.0) -> bool:
        return self.worst_ratio > 1.0 + tolerance


def change_rate(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """max |Δx| / Δt per column of x (samples, columns) between consecutive samples at times t: the rate a
    controller at that sampling sees (0 with fewer than two samples). Steps under 1e-9 s are left out: the
    end sample may sit a rounding away from the last regular one."""
    dt = np.diff(t)
    ok = dt > 1e-9
    if not ok.any():
        return np.zeros(x.shape[1:])
    return (np.abs(np.diff(x, axis=0))[ok] / dt[ok, None]).max(axis=0)


def check_samples(t, samples, limits: Limits) -> LimitCheck:
    """Peaks of sampled |v|, |a|, |jerk| (and |torque| and its rate, when sampled and limited, and the
    position, when the joints have ranges) against the limits.

    The jerk peak is the larger of the sampled jerk and the acceleration's change between consecutive
    samples over their spacing: the jerk a controller running at this rate sees, which also catches a
    step in acceleration (there the jerk is unbounded and this number grows with the rate).

    Parameters
    ----------
    t : array (samples,)
        Sample times, s, increasing.
    samples : mapping
        ``velocity``, ``acceleration``, ``jerk``: arrays (samples, joints).
    limits : alcpso.schema.Limits
        Per-joint limits.

    Returns
    -------
    LimitCheck

    Examples
    --------
    >>> import numpy as np
    >>> from alcpso.schema import Limits
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> s = {"velocity": t[:, None], "acceleration": np.ones((11, 1)), "jerk": np.zeros((11, 1))}
    >>> check_samples(t, s, Limits((2.0,), (2.0,), (1.0,), 60.0)).worst
    'velocity[q1]'
    """
    t = np.asarray(t, float)
    lim = limit_arrays(limits)
    a = np.asarray(samples["acceleration"], float)
    jerk = np.maximum(np.abs(np.asarray(samples["jerk"], float)).max(axis=0), change_rate(t, a))
    peak = {"velocity": np.abs(np.asarray(samples["velocity"], float)).max(axis=0),
            "acceleration": np.abs(a).max(axis=0), "jerk": jerk}
    rate = float(1.0 / np.median(np.diff(t))) if len(t) > 1 else float("inf")
    ratio = {k: peak[k] / lim[k] for k in KINDS}
    if "torque" in samples and getattr(limits, "torque_nm", None) is not None:
        peak["torque"] = np.abs(np.asarray(samples["torque"], float)).max(axis=0)
        ratio["torque"] = peak["torque"] / np.asarray(limits.torque_nm, float)
    if "torque" in samples and getattr(limits, "torque_rate_nm_s", None) is not None:
        peak["torque_rate"] = change_rate(t, np.asarray(samples["torque"], float))     # what a drive sees
        ratio["torque_rate"] = peak["torque_rate"] / np.asarray(limits.torque_rate_nm_s, float)
    if "position" in samples and getattr(limits, "position_deg", None) is not None:
        # the joint ranges: |q - middle| over half the range (above 1 is outside); an open side is not a bound
        lo, hi = np.asarray(limits.position_deg, float).T
        q = np.asarray(samples["position"], float)
        both = np.isfinite(lo) & np.isfinite(hi)
        mid, half = np.where(both, (lo + hi) / 2, 0.0), np.where(both, (hi - lo) / 2, 1.0)
        one = np.maximum(np.where(np.isfinite(hi), q - hi, -np.inf), np.where(np.isfinite(lo), lo - q, -np.inf))
        peak["position"] = np.abs(q - mid).max(axis=0)
        ratio["position"] = np.where(both, peak["position"] / half, np.where(one.max(axis=0) > 0, np.inf, 0.0))
    return LimitCheck(rate, len(t), peak, ratio)


def check_trajectory(trajectory, limits: Limits, rate_hz: float = 1000.0) -> LimitCheck:
    """Sample ``trajectory`` at ``rate_hz`` and check every sample against every limit.

    Parameters
    ----------
    trajectory : Trajectory or RetimedPath
        Anything with ``sample(rate_hz)``.
    limits : alcpso.schema.Limits
        Per-joint limits.
    rate_hz : float
        Samples per second.

    Returns
    -------
    LimitCheck

    Examples
    --------
    >>> from alcpso import load, TimeJerkProblem
    >>> p = TimeJerkProblem.from_environment(load())
    >>> check_trajectory(p.trajectory(p.uniform_start()), p.limits).worst_ratio < 1
    True
    """
    t, samples = trajectory.sample(rate_hz)
    return check_samples(t, samples, limits)


# ---------------------------------------------------------------------------------------------
# the controller's file


CSV_NAMES = (("q", "position"), ("v", "velocity"), ("a", "acceleration"), ("jerk", "jerk"))
NUMBER = re.compile(r"[0-9]+")
FORBIDDEN = (",", '"', "\n", "\r")      # the header is written unquoted: these would split or break it


def column(kind: str, joint: str) -> str:
    """A column of the controller's file: ``q3`` for a joint named by its number, ``q_panda_joint3`` else,
    so that a name never runs into its kind."""
    return f"{kind}{joint}" if NUMBER.fullmatch(joint) else f"{kind}_{joint}"


def check_joint_names(joint_names, joints: int | None = None) -> list[str]:
    """The names of a file's joints, refused (InputError, one line) when their header would not read back
    as the same joints: a wrong count, a duplicate, an empty name or one with a comma, quote or newline."""
    names = list(joint_names)
    if joints is not None and len(names) != joints:
        raise InputError(f"joint names: {len(names)} names for {joints} joints ({', '.join(map(repr, names))})")
    for name in names:
        if not isinstance(name, str) or not name:
            raise InputError(f"joint names: {name!r} is not a joint name (a non-empty string)")
        if any(c in name for c in FORBIDDEN):
            raise InputError(f"joint names: {name!r} holds a comma, quote or newline, which the CSV header "
                             "cannot hold")
        if names.count(name) > 1:
            raise InputError(f"joint names: {name!r} names two joints")
    return names


def write_csv(target, trajectory, rate_hz: float, dynamics=None,
              joint_names=None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The trajectory sampled at ``rate_hz``, written whole: columns t, then q, v, a, jerk per joint.

    A column is its kind and its joint's name (``joint_names``, e.g. a URDF's: ``q_panda_joint1``), so
    that a controller's engineer can tell which joint it drives; a joint without a name (``joint_names``
    None: a planar or DH arm) is named by its number (``q1``), as the file always was. With ``dynamics``
    (an :class:`alcpso.models.dynamics.ArmDynamics`), the joint torques follow as tau columns (N m), and
    the samples returned hold them as ``torque``. Returns the samples written, so a caller can check them
    against the limits.
    """
    names = None if joint_names is None else check_joint_names(joint_names)     # before sampling
    t, samples = trajectory.sample(rate_hz)
    joints = samples["position"].shape[1]
    names = [str(j + 1) for j in range(joints)] if names is None else check_joint_names(names, joints)
    columns = {"t": t}
    for j, joint in enumerate(names):
        for kind, key in CSV_NAMES:
            columns[column(kind, joint)] = samples[key][:, j]
    if dynamics is not None:
        from .dynamics import along

        samples = {**samples, "torque": along(dynamics, samples)}
        for j, joint in enumerate(names):
            columns[column("tau", joint)] = samples["torque"][:, j]
    data = np.column_stack(list(columns.values()))
    with atomic_path(target) as tmp:
        np.savetxt(tmp, data, delimiter=",", header=",".join(columns), comments="", fmt="%.12g",
                   encoding="utf-8")
    return t, samples


def _joint_of(kind: str, col: str) -> str | None:
    """The joint a column names if it is of ``kind`` (``q3`` -> ``3``, ``q_elbow`` -> ``elbow``), else None."""
    if col.startswith(kind + "_") and len(col) > len(kind) + 1:
        return col[len(kind) + 1:]
    rest = col[len(kind):] if col.startswith(kind) else ""
    return rest if NUMBER.fullmatch(rest) else None


def _joints(path, header: list[str]) -> list[str]:
    """The joints a file's header names, in order; InputError naming the file and the first column that
    is not where the layout of ``write_csv`` puts it."""
    def bad(i: int, expected: str) -> InputError:
        found = repr(header[i]) if i < len(header) else "missing"
        return InputError(f"{path}: column {i + 1} is {found}, not {expected}: not a file of alcpso solve --csv "
                          "(t, then q, v, a, jerk per joint, then tau per joint)")

    if not header or header[0] != "t":
        raise bad(0, "'t'")
    joints, i = [], 1
    while i < len(header) and (joint := _joint_of("q", header[i])) is not None:
        if joint in joints:
            raise bad(i, f"a joint's first column (joint {joint!r} came before)")
        for k, (kind, _) in enumerate(CSV_NAMES[1:], 1):
            if i + k >= len(header) or _joint_of(kind, header[i + k]) != joint:
                raise bad(i + k, repr(column(kind, joint)))
        joints.append(joint)
        i += len(CSV_NAMES)
    if not joints:
        raise bad(1, "a joint's q column ('q1' or 'q_<joint name>')")
    if i < len(header):                 # the torques: one per joint, in the same order
        for k, joint in enumerate(joints):
            if i + k >= len(header) or _joint_of("tau", header[i + k]) != joint:
                raise bad(i + k, repr(column("tau", joint)) + (" or a next joint's q column" if k == 0 else ""))
        if i + len(joints) < len(header):
            raise bad(i + len(joints), "the end of the header")
    return joints


CSV_CAP = 4 << 30             # bytes: about two hours of 1 kHz samples of a 7-joint arm with torques


def _read(path) -> bytes:
    from ..base.inputs import read_bytes

    return read_bytes(path, "controller file", CSV_CAP)


def _header(data: bytes) -> list[str]:
    line = data.split(b"\n", 1)[0].decode("utf-8", errors="replace")
    return next(csv.reader([line]), [])


def csv_joint_names(path) -> list[str] | None:
    """The joint names of a file of ``write_csv``, as its ``joint_names`` (so that the file can be
    written again the same): None for joints named by their numbers in order (``q1``, ``q2``, ...)."""
    joints = _joints(path, _header(_read(path)))
    return None if joints == [str(j + 1) for j in range(len(joints))] else joints


def read_csv(path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """A file of ``write_csv`` (or ``alcpso solve --csv``) back as times and samples: ``position``,
    ``velocity``, ``acceleration``, ``jerk``, each (samples, joints), the joints in the file's order
    (their names: :func:`csv_joint_names`)."""
    import pandas as pd

    raw = _read(path)
    header = _header(raw)
    joints = len(_joints(path, header))
    try:
        data = pd.read_csv(io.BytesIO(raw), header=None, skiprows=1, dtype=float).to_numpy()
    except ValueError as e:         # pandas' EmptyDataError and an unreadable number are ValueErrors
        raise InputError(f"{path}: its samples cannot be read ({e})") from None
    if data.shape[1] != len(header):
        raise InputError(f"{path}: rows of {data.shape[1]} values under a header of {len(header)} columns")
    return data[:, 0], {key: data[:, 1 + k:1 + len(CSV_NAMES) * joints:len(CSV_NAMES)]
                        for k, (_, key) in enumerate(CSV_NAMES)}
