"""A solved joint trajectory you call at any times: ``traj(t, order)`` for q, v, a or jerk (toppra style)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..base.errors import InputError
from .spline import Knots

ORDERS = {0: "position", 1: "velocity", 2: "acceleration", 3: "jerk"}


def sample_times(duration: float, rate_hz: float) -> np.ndarray:
    """0, 1/rate, 2/rate, ... up to ``duration``, the end included: the one grid every sampled output uses.

    The end is appended when the rate does not divide the duration, so a controller's file ends where
    the motion does; ``1e-9`` keeps a duration that is a whole number of periods from gaining a twin.

    Examples
    --------
    >>> sample_times(0.25, 10.0)
    array([0.  , 0.1 , 0.2 , 0.25])
    """
    if not (rate_hz > 0 and np.isfinite(rate_hz)):
        raise InputError(f"rate must be a positive number of samples per second, got {rate_hz!r}")
    count = int(np.floor(duration * rate_hz + 1e-9)) + 1
    t = np.arange(count) / rate_hz
    return t if t[-1] >= duration else np.append(t, duration)


@dataclass(frozen=True)
class Trajectory:
    """Piecewise-cubic joint trajectory on [0, duration]; values are (len(t), joints)."""

    knot_times: np.ndarray      # (n + 1,)
    knot_positions: np.ndarray  # (N, n + 1), virtual knots included
    knot_accelerations: np.ndarray  # (N, n + 1)
    _coefficients: np.ndarray   # (4, n, N) power basis per interval, highest power first

    @classmethod
    def from_knots(cls, knots: Knots, index: int = 0) -> Trajectory:
        """Row ``index`` of a solved batch."""
        return cls(knots.t[index].copy(), knots.q[index].copy(), knots.M[index].copy(),
                   knots.coefficients()[index].copy())

    @property
    def h(self) -> np.ndarray:
        return np.diff(self.knot_times)

    @property
    def duration(self) -> float:
        return float(self.knot_times[-1])

    @property
    def joints(self) -> int:
        return self.knot_positions.shape[0]

    def __call__(self, t, order: int = 0) -> np.ndarray:
        """Values of derivative ``order`` (0..3) at times t (clipped to [0, duration]).

        An interval is closed on the left, so jerk at a knot is the jerk of the interval it starts.
        """
        if order not in ORDERS:
            raise ValueError(f"order must be one of 0, 1, 2, 3 (q, v, a, jerk), got {order!r}")
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        i = np.clip(np.searchsorted(self.knot_times, t, side="right") - 1, 0, len(self.knot_times) - 2)
        s = (t - self.knot_times[i])[..., None]
        d, c, b, a = (self._coefficients[k][i] for k in range(4))
        if order == 0:
            return ((d * s + c) * s + b) * s + a
        if order == 1:
            return (3.0 * d * s + 2.0 * c) * s + b
        if order == 2:
            return 6.0 * d * s + 2.0 * c
        return np.broadcast_to(6.0 * d, s.shape[:-1] + (self.joints,)).copy()

    def sample(self, rate_hz: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Times of ``sample_times`` at ``rate_hz`` and q, v, a, jerk there."""
        t = sample_times(self.duration, rate_hz)
        return t, {name: self(t, order) for order, name in ORDERS.items()}
