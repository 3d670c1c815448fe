"""The trapezoidal time law every path is travelled by, and the checks that its ramps fit."""

from __future__ import annotations

import numpy as np


class _TimeLaw:
    """The trapezoidal law of u from 0 to ``_total`` with ramps of ``_ramp`` lasting ``ramp_time_s``.

    Subclasses give ``_total``, ``_ramp``, ``ramp_time_s`` and ``plan_points``, ``point(u)`` and
    ``tangent(u)`` (dX/du).
    """

    # -- the time law -------------------------------------------------------------------------

    @property
    def acceleration(self) -> float:
        """Acceleration of u on the ramps (ramp = ½·a·ramp_time²)."""
        return 2.0 * self._ramp / self.ramp_time_s ** 2

    @property
    def cruise_rate(self) -> float:
        """Rate of u during the cruise."""
        return self.acceleration * self.ramp_time_s

    @property
    def cruise_time(self) -> float:
        return (self._total - 2.0 * self._ramp) / self.cruise_rate

    @property
    def duration(self) -> float:
        return 2.0 * self.ramp_time_s + self.cruise_time

    def travelled(self, t) -> np.ndarray:
        """u(t); held at 0 before the start and at its total after the end."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        a, ta, w = self.acceleration, self.ramp_time_s, self.cruise_rate
        t_dec = ta + self.cruise_time
        up = 0.5 * a * t ** 2
        cruise = self._ramp + w * (t - ta)
        down = self._total - 0.5 * a * (self.duration - t) ** 2
        return np.where(t <= ta, up, np.where(t <= t_dec, cruise, down))

    def travel_rate(self, t) -> np.ndarray:
        """du/dt; zero outside [0, duration]."""
        t = np.asarray(t, dtype=float)
        tc = np.clip(t, 0.0, self.duration)
        a, ta, w = self.acceleration, self.ramp_time_s, self.cruise_rate
        t_dec = ta + self.cruise_time
        rate = np.where(tc <= ta, a * tc, np.where(tc <= t_dec, w, a * (self.duration - tc)))
        return np.where((t < 0) | (t > self.duration), 0.0, rate)

    def _law_at(self, t: float) -> tuple[float, float]:
        """u(t) and du/dt at one time, in plain floats: the IK asks thousands of times."""
        d, a, ta, w = self.duration, self.acceleration, self.ramp_time_s, self.cruise_rate
        if t < 0.0 or t > d:
            return (0.0 if t < 0.0 else self._total), 0.0
        if t <= ta:
            return 0.5 * a * t * t, a * t
        if t <= ta + self.cruise_time:
            return self._ramp + w * (t - ta), w
        return self._total - 0.5 * a * (d - t) * (d - t), a * (d - t)

    def target(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The desired tip and its velocity at one time t (``position(t)``, ``velocity(t)``): the IK's
        right-hand side asks for both at every step."""
        return self.position(t), self.velocity(t)

    def times_at(self, u) -> np.ndarray:
        """The times where u(t) reaches the values ``u``: the law inverted in closed form."""
        u = np.asarray(u, dtype=float)
        a, ta, w, d = self.acceleration, self.ramp_time_s, self.cruise_rate, self.duration
        up = np.sqrt(2.0 * np.clip(u, 0.0, None) / a)
        cruise = ta + (u - self._ramp) / w
        down = d - np.sqrt(2.0 * np.clip(self._total - u, 0.0, None) / a)
        return np.where(u <= self._ramp, up, np.where(u <= self._total - self._ramp, cruise, down))

    def plan_parameters(self) -> np.ndarray:
        """The ``plan_points`` equally spaced values of u, both ends included."""
        return np.linspace(0.0, self._total, self.plan_points)

    def plan_times(self) -> np.ndarray:
        """Times where u reaches the plan parameters."""
        t = self.times_at(self.plan_parameters())
        t[0], t[-1] = 0.0, self.duration          # exact ends, whatever the rounding above
        return t

    def _law_breakpoints(self) -> tuple[float, ...]:
        ta, tc = self.ramp_time_s, self.cruise_time
        return (0.0, ta, ta + tc, 2 * ta + tc)

    def breakpoints(self) -> tuple[float, ...]:
        """Where the desired acceleration jumps (an ODE solver keeps its order only if it is not
        asked to step across them): the ends of the ramps, and a polyline's corners."""
        return self._law_breakpoints()

    # -- the curve ------------------------------------------------------------------------------

    def position(self, t) -> np.ndarray:
        """Desired tip position (..., dimension) in mm."""
        return self.point(self.travelled(t))

    def velocity(self, t) -> np.ndarray:
        """Desired tip velocity (..., dimension) in mm/s."""
        return self.tangent(self.travelled(t)) * self.travel_rate(t)[..., None]

    def plan_positions(self) -> np.ndarray:
        """The desired tip at the plan points (plan_points, dimension), mm."""
        return self.point(self.plan_parameters())

    def dense(self, n: int = 721) -> np.ndarray:
        """``n`` points equally spaced in u along the whole path, for drawing (n, dimension)."""
        return self.point(np.linspace(0.0, self._total, n))

    def corners(self) -> np.ndarray:
        """The values of u where the curve's pieces meet (none on an arc): a sampled stretch of the
        path includes them, so that no sharp corner is cut."""
        return np.zeros(0)


class _Arc(_TimeLaw):
    """A circle's law runs in central angle: ``turn_deg`` in all, ramps of ``ramp_deg``."""

    @property
    def _total(self) -> float:
        return self.turn_deg

    @property
    def _ramp(self) -> float:
        return self.ramp_deg

    @property
    def length_mm(self) -> float:
        return float(self.radius_mm * np.deg2rad(self.turn_deg))


def check_arc_ramps(ramp_deg: float, turn_deg: float) -> None:
    """The ramps of an arc fit in its turn (they may meet in the middle); ValueError if not."""
    if 2 * ramp_deg > turn_deg:
        raise ValueError(f"ramp_deg ({ramp_deg:g}) must be at most half of turn_deg ({turn_deg:g})")




def check_segment_ramps(ramp_mm: float, length_mm: float) -> None:
    """The ramps of a line or polyline fit in its length; ValueError if not."""
    if 2 * ramp_mm > length_mm:
        raise ValueError(f"ramp_mm ({ramp_mm:g}) must be at most half of the path's length "
                         f"({length_mm:g} mm)")


