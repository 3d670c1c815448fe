"""A circle in the plane (the paper's task) and a circle in space."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ... import schema
from .timelaw import _Arc, check_arc_ramps


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


@dataclass(frozen=True)

class CirclePath(schema.Path, _Arc):
    """A counter-clockwise arc of a circle in the plane, travelled by the trapezoidal law of its
    central angle α(t) (the ``[path]`` section of the paper's task).

    ``angle`` is α itself, from 0 to ``turn_deg``; the point is at polar angle ``start_angle_deg + α``.
    """

    def __post_init__(self) -> None:
        if len(self.center_mm) != 2 or self.normal is not None:
            raise ValueError("CirclePath is a circle in the plane: center_mm has 2 values and no normal "
                             "(a circle in space is a SpaceCircle)")
        if self.start_angle_deg is None:
            raise ValueError("CirclePath needs start_angle_deg (paths.from_environment finds it from the "
                             "start configuration when the environment leaves it out)")
        if not (self.radius_mm > 0 and self.turn_deg > 0 and self.ramp_deg > 0 and self.ramp_time_s > 0):
            raise ValueError("radius, turn, ramp angle and ramp time must be positive")
        check_arc_ramps(self.ramp_deg, self.turn_deg)
        if self.plan_points < 2:
            raise ValueError(f"plan_points must be >= 2, got {self.plan_points}")

    @classmethod
    def from_environment(cls, path: schema.Path) -> CirclePath:
        """The arc of a validated [path] section (which has a start_angle_deg)."""
        return cls(**{f.name: getattr(path, f.name) for f in fields(schema.Path)})

    dimension = 2

    # the paper's names for the law of the central angle
    def angle(self, t) -> np.ndarray:
        """α(t) in degrees; held at 0 before the start and at ``turn_deg`` after the end."""
        return self.travelled(t)

    def angle_rate(self, t) -> np.ndarray:
        """α̇(t) in deg/s; zero outside [0, duration]."""
        return self.travel_rate(t)

    def point(self, alpha) -> np.ndarray:
        th = np.deg2rad(self.start_angle_deg + np.asarray(alpha, dtype=float))
        cx, cy = self.center_mm
        return np.stack([cx + self.radius_mm * np.cos(th), cy + self.radius_mm * np.sin(th)], axis=-1)

    def tangent(self, alpha) -> np.ndarray:
        th = np.deg2rad(self.start_angle_deg + np.asarray(alpha, dtype=float))
        k = self.radius_mm * np.pi / 180.0
        return np.stack([-k * np.sin(th), k * np.cos(th)], axis=-1)

    def position(self, t) -> np.ndarray:
        """Desired tip position (..., 2) in mm."""
        return self.point(self.angle(t))

    def velocity(self, t) -> np.ndarray:
        """Desired tip velocity (..., 2) in mm/s."""
        th = np.deg2rad(self.start_angle_deg + self.angle(t))
        speed = self.radius_mm * np.deg2rad(self.angle_rate(t))     # mm/s along the circle
        return np.stack([-speed * np.sin(th), speed * np.cos(th)], axis=-1)

    def distance(self, p) -> np.ndarray:
        """Distance (...,) in mm of points (..., 2) from the arc (the whole circle if it turns 360°)."""
        d = np.asarray(p, dtype=float) - np.asarray(self.center_mm)
        return _arc_distance(d[..., 0], d[..., 1], np.zeros(d.shape[:-1]), self.radius_mm,
                             np.deg2rad(self.start_angle_deg), np.deg2rad(self.turn_deg))


def _arc_distance(x, y, z, r, start, turn) -> np.ndarray:
    """Distance of (x, y, z) in the circle's frame (centre at 0, plane z = 0) from the arc of radius
    r from polar angle ``start`` over ``turn`` radians counter-clockwise."""
    rho = np.hypot(x, y)
    on_circle = np.hypot(rho - r, z)
    if turn >= 2.0 * np.pi:
        return on_circle
    rel = np.mod(np.arctan2(y, x) - start, 2.0 * np.pi)
    inside = rel <= turn
    ends = [np.array([r * np.cos(a), r * np.sin(a)]) for a in (start, start + turn)]
    to_end = np.minimum(*(np.sqrt((x - e[0]) ** 2 + (y - e[1]) ** 2 + z ** 2) for e in ends))
    return np.where(inside, on_circle, to_end)


@dataclass(frozen=True)
class SpaceCircle(_Arc):
    """A circle in space, counter-clockwise about ``normal`` (right-hand rule), starting at the polar
    angle where ``start_tip`` projects onto it; timed by its central angle as ``CirclePath``."""

    center_mm: tuple[float, float, float]
    normal: tuple[float, float, float]
    radius_mm: float
    turn_deg: float
    ramp_deg: float
    ramp_time_s: float
    plan_points: int
    start_tip: tuple[float, float, float]

    dimension = 3

    def __post_init__(self) -> None:
        n = np.asarray(self.normal, dtype=float)
        if n.shape != (3,) or not np.linalg.norm(n) > 0:
            raise ValueError(f"normal must be 3 values of nonzero length, got {self.normal!r}")
        if not (self.radius_mm > 0 and self.turn_deg > 0 and self.ramp_deg > 0 and self.ramp_time_s > 0):
            raise ValueError("radius, turn, ramp angle and ramp time must be positive")
        check_arc_ramps(self.ramp_deg, self.turn_deg)
        n = _unit(n)
        w = np.asarray(self.start_tip, dtype=float) - np.asarray(self.center_mm, dtype=float)
        w = w - (w @ n) * n
        if np.linalg.norm(w) < 1e-9 * max(1.0, self.radius_mm):
            raise ValueError("the start tip lies on the circle's axis: its projection onto the circle, "
                             "where the path starts, is not defined")
        e1 = _unit(w)
        object.__setattr__(self, "_frame", np.stack([e1, np.cross(n, e1), n]))   # rows e1, e2, n

    def point(self, alpha) -> np.ndarray:
        th = np.deg2rad(np.asarray(alpha, dtype=float))[..., None]
        e1, e2, _ = self._frame
        return np.asarray(self.center_mm) + self.radius_mm * (np.cos(th) * e1 + np.sin(th) * e2)

    def tangent(self, alpha) -> np.ndarray:
        th = np.deg2rad(np.asarray(alpha, dtype=float))[..., None]
        e1, e2, _ = self._frame
        return self.radius_mm * np.pi / 180.0 * (-np.sin(th) * e1 + np.cos(th) * e2)

    def distance(self, p) -> np.ndarray:
        """Distance (...,) in mm of points (..., 3) from the arc."""
        local = (np.asarray(p, dtype=float) - np.asarray(self.center_mm)) @ self._frame.T
        return _arc_distance(local[..., 0], local[..., 1], local[..., 2], self.radius_mm, 0.0,
                             np.deg2rad(self.turn_deg))


