"""A sampled trajectory, as a controller reads it: the check of every sample against every limit,
and the file of samples (``alcpso solve --csv``).

Anything with ``sample(rate_hz)`` is checked the same way: our :class:`alcpso.models.trajectory.Trajectory`
and the peers' trajectories of :mod:`alcpso.peers.controllers`, all sampled on the one grid of
:func:`alcpso.models.trajectory.sample_times`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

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
    jerk = np.abs(np.asarray(samples["jerk"], float)).max(axis=0)
    dt = np.diff(t)
    if len(t) > 1:
        ok = dt > 1e-9          # the end sample may sit a rounding away from the last regular one
        if ok.any():
            jerk = np.maximum(jerk, (np.abs(np.diff(a, axis=0))[ok] / dt[ok, None]).max(axis=0))
    peak = {"velocity": np.abs(np.asarray(samples["velocity"], float)).max(axis=0),
            "acceleration": np.abs(a).max(axis=0), "jerk": jerk}
    rate = float(1.0 / np.median(dt)) if len(t) > 1 else float("inf")
    ratio = {k: peak[k] / lim[k] for k in KINDS}
    if "torque" in samples and getattr(limits, "torque_nm", None) is not None:
        peak["torque"] = np.abs(np.asarray(samples["torque"], float)).max(axis=0)
        ratio["torque"] = peak["torque"] / np.asarray(limits.torque_nm, float)
    if "torque" in samples and getattr(limits, "torque_rate_nm_s", None) is not None and len(t) > 1:
        # the torque's change between samples over their spacing, as the jerk's above: what a drive sees
        ok = dt > 1e-9
        step = np.abs(np.diff(np.asarray(samples["torque"], float), axis=0))[ok] / dt[ok, None]
        peak["torque_rate"] = step.max(axis=0) if ok.any() else np.zeros(step.shape[1])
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


def write_csv(target, trajectory, rate_hz: float, dynamics=None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The trajectory sampled at ``rate_hz``, written whole: columns t, q1, v1, a1, jerk1, q2, ...

    With ``dynamics`` (an :class:`alcpso.models.dynamics.ArmDynamics`), the joint torques follow as tau1 ..
    tauN (N m), and the samples returned hold them as ``torque``. Returns the samples written, so a
    caller can check them against the limits.
    """
    t, samples = trajectory.sample(rate_hz)
    joints = samples["position"].shape[1]
    columns = {"t": t}
    for j in range(joints):
        for name, key in CSV_NAMES:
            columns[f"{name}{j + 1}"] = samples[key][:, j]
    if dynamics is not None:
        from .dynamics import along

        samples = {**samples, "torque": along(dynamics, samples)}
        for j in range(joints):
            columns[f"tau{j + 1}"] = samples["torque"][:, j]
    data = np.column_stack(list(columns.values()))
    with atomic_path(target) as tmp:
        np.savetxt(tmp, data, delimiter=",", header=",".join(columns), comments="", fmt="%.12g")
    return t, samples


def read_csv(path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """A file of ``write_csv`` (or ``alcpso solve --csv``) back as times and samples."""
    import pandas as pd

    df = pd.read_csv(path)
    joints = sum(1 for c in df.columns if c.startswith("q"))
    return df["t"].to_numpy(), {key: df[[f"{name}{j + 1}" for j in range(joints)]].to_numpy()
                                for name, key in CSV_NAMES}
