"""Desired tip paths with one interface: a circle (in the plane or in space), a line and a polyline.

Each path is a curve X(u) of a path parameter u (degrees of central angle for a circle, millimetres
of arc length for a line or a polyline) travelled by a trapezoidal time law u(t): uniform
acceleration over the first ``ramp`` of u in ``ramp_time_s``, cruise, uniform deceleration over the
last ``ramp``, so the tip starts and stops at rest. What the inverse kinematics and the accuracy need
is the same for every kind:

- ``position(t)``, ``velocity(t)``: the desired tip and its velocity (..., dimension), mm and mm/s;
- ``duration``, ``breakpoints()``: where the desired acceleration jumps (ramp ends, polyline corners);
- ``plan_times()`` and ``plan_positions()``: the plan points, equally spaced in u, both ends included;
- ``length_mm``: the length of the curve; ``dense(n)``: points along it, for drawing;
- ``distance(p)``: every point's distance from the curve (..., ) mm, for the path accuracy.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from . import schema
from .errors import InputError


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


def arc_lengths(points) -> np.ndarray:
    """The arc length at each point of a polyline (0 at the first), mm."""
    p = np.asarray(points, dtype=float)
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])


def zero_segment(points) -> int | None:
    """The index k of the first segment from point k to k + 1 of zero length, or None."""
    p = np.asarray(points, dtype=float)
    same = np.all(p[1:] == p[:-1], axis=1)
    return int(np.argmax(same)) if same.any() else None


def check_segment_ramps(ramp_mm: float, length_mm: float) -> None:
    """The ramps of a line or polyline fit in its length; ValueError if not."""
    if 2 * ramp_mm > length_mm:
        raise ValueError(f"ramp_mm ({ramp_mm:g}) must be at most half of the path's length "
                         f"({length_mm:g} mm)")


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


def _corners(p: np.ndarray, radius: float):
    """Each inner corner's blend: (tangent distance from the corner, turn angle) per corner."""
    d = np.diff(p, axis=0)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    turn = np.arccos(np.clip((d[:-1] * d[1:]).sum(axis=1), -1.0, 1.0))     # 0: straight on
    return radius * np.tan(0.5 * turn), turn, d


def check_corner_radius(points, radius: float) -> None:
    """Blends of ``radius`` fit: each takes at most half of each segment beside it, and no corner
    turns back on itself; ValueError if not."""
    if radius <= 0:
        return
    p = np.asarray(points, dtype=float)
    if p.shape[0] < 3:
        raise ValueError("corner_radius_mm is for a polyline's inner corners; this path has none")
    cut, turn, _ = _corners(p, radius)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    if np.any(turn > np.pi - 1e-6):
        k = int(np.argmax(turn))
        raise ValueError(f"corner_radius_mm: the path turns back on itself at points_mm[{k + 1}]; no arc blends it")
    room = np.minimum(seg[:-1], seg[1:]) / 2
    if np.any(cut > room):
        k = int(np.argmax(cut - room))
        raise ValueError(f"corner_radius_mm = {radius:g} does not fit at points_mm[{k + 1}]: its blend needs "
                         f"{cut[k]:.4g} mm of each segment beside it, at most half of each ({room[k]:.4g} mm)")


def corner_offsets(points, radius: float) -> np.ndarray:
    """How far each blended corner's arc passes from the sharp corner, mm: r (1 / cos(θ/2) - 1)."""
    if radius <= 0:
        return np.zeros(max(0, len(points) - 2))
    _, turn, _ = _corners(np.asarray(points, dtype=float), radius)
    return radius * (1.0 / np.cos(0.5 * turn) - 1.0)


@dataclass(frozen=True)
class Polyline(_TimeLaw):
    """Straight segments through ``points_mm`` (a line is two points), timed by arc length; with
    ``corner_radius_mm`` > 0 each inner corner is replaced by the arc of that radius tangent to both
    segments, and u is the arc length of the blended curve.

    Each piece is a line from A to B (radius 0) or an arc (``C + r (cos(σ/r) E1 + sin(σ/r) E2)``), σ
    the arc length from the piece's start; without blends the segments are computed as they always
    were (the same bits).
    """

    points_mm: tuple[tuple[float, ...], ...]
    ramp_mm: float
    ramp_time_s: float
    plan_points: int
    corner_radius_mm: float = 0.0

    def __post_init__(self) -> None:
        p = np.asarray(self.points_mm, dtype=float)
        if p.ndim != 2 or p.shape[0] < 2 or p.shape[1] not in (2, 3):
            raise ValueError(f"a polyline needs at least 2 points of 2 or 3 coordinates, got shape {p.shape}")
        k = zero_segment(p)
        if k is not None:
            raise ValueError(f"points {k + 1} and {k + 2} are equal: a segment of zero length")
        if not (self.ramp_mm > 0 and self.ramp_time_s > 0):
            raise ValueError("ramp_mm and ramp_time_s must be positive")
        if not self.corner_radius_mm >= 0:
            raise ValueError(f"corner_radius_mm must be >= 0, got {self.corner_radius_mm!r}")
        check_corner_radius(p, self.corner_radius_mm)
        object.__setattr__(self, "_p", p)
        object.__setattr__(self, "_pieces", self._build(p))
        check_segment_ramps(self.ramp_mm, self.length_mm)

    def _build(self, p: np.ndarray) -> dict[str, np.ndarray]:
        r = self.corner_radius_mm
        cut, turn, d = _corners(p, r) if p.shape[0] > 2 else (np.zeros(0), np.zeros(0), np.diff(p, axis=0))
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
        dim = p.shape[1]
        A, B, C, E1, E2, R, L = [], [], [], [], [], [], []
        start = p[0]
        zero = np.zeros(dim)
        for i in range(p.shape[0] - 1):
            blend = i < cut.size and cut[i] > 0
            end = p[i + 1] - cut[i] * d[i] if blend else p[i + 1]       # sharp corners: the points as given
            A.append(start), B.append(end), C.append(zero), E1.append(zero), E2.append(zero), R.append(0.0)
            L.append(float(np.linalg.norm(end - start)))
            if blend:
                bis = d[i + 1] - d[i]
                centre = p[i + 1] + r / np.cos(0.5 * turn[i]) * bis / np.linalg.norm(bis)
                A.append(end), B.append(end), C.append(centre), E1.append((end - centre) / r), E2.append(d[i])
                R.append(r), L.append(r * float(turn[i]))
                start = p[i + 1] + cut[i] * d[i + 1]
            else:
                start = p[i + 1]
        out = {k: np.array(v, dtype=float) for k, v in
               (("A", A), ("B", B), ("C", C), ("E1", E1), ("E2", E2), ("R", R), ("L", L))}
        out["s"] = np.concatenate([[0.0], np.cumsum(out["L"])])
        return out

    @property
    def dimension(self) -> int:
        return self._p.shape[1]

    @property
    def _s(self) -> np.ndarray:
        return self._pieces["s"]

    @property
    def _total(self) -> float:
        return float(self._s[-1])

    @property
    def _ramp(self) -> float:
        return self.ramp_mm

    @property
    def length_mm(self) -> float:
        return float(self._s[-1])

    def breakpoints(self) -> tuple[float, ...]:
        """The law's ramps and every piece's end (a corner, or where a blend meets a segment)."""
        corners = self.times_at(self._s[1:-1])
        return tuple(sorted({*self._law_breakpoints(), *(float(t) for t in corners)}))

    def _segment(self, s) -> tuple[np.ndarray, np.ndarray]:
        s = np.clip(np.asarray(s, dtype=float), 0.0, self._s[-1])
        k = np.clip(np.searchsorted(self._s, s, side="right") - 1, 0, len(self._s) - 2)
        return s - self._s[k], k

    def point(self, s) -> np.ndarray:
        sig, k = self._segment(s)
        q = self._pieces
        r = q["R"][k]
        arc = r > 0
        phi = np.where(arc, sig / np.where(arc, r, 1.0), 0.0)[..., None]
        frac = (sig / (self._s[k + 1] - self._s[k]))[..., None]
        line = q["A"][k] + frac * (q["B"][k] - q["A"][k])
        bend = q["C"][k] + r[..., None] * (np.cos(phi) * q["E1"][k] + np.sin(phi) * q["E2"][k])
        return np.where(arc[..., None], bend, line)

    def tangent(self, s) -> np.ndarray:
        sig, k = self._segment(s)
        q = self._pieces
        r = q["R"][k]
        arc = r > 0
        phi = np.where(arc, sig / np.where(arc, r, 1.0), 0.0)[..., None]
        bend = -np.sin(phi) * q["E1"][k] + np.cos(phi) * q["E2"][k]
        line = (q["B"][k] - q["A"][k]) / (self._s[k + 1] - self._s[k])[..., None]
        return np.where(arc[..., None], bend, line)

    def dense(self, n: int = 721) -> np.ndarray:
        """Points along the path with every corner (and blend end) included, for drawing."""
        s = np.union1d(np.linspace(0.0, self._total, n), self._s)
        return self.point(s)

    def distance(self, p) -> np.ndarray:
        """Distance (...,) in mm of points (..., dimension) from the nearest piece (segment or blend)."""
        p = np.asarray(p, dtype=float)[..., None, :]                  # (..., 1, d)
        q = self._pieces
        arc = q["R"] > 0
        a = q["A"][~arc]
        ab = q["B"][~arc] - a                                          # (S, d)
        lam = np.clip(((p - a) * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
        to_line = np.linalg.norm(p - (a + lam[..., None] * ab), axis=-1)
        if not arc.any():
            return to_line.min(axis=-1)
        rel = p - q["C"][arc]                                          # (..., B, d)
        x = (rel * q["E1"][arc]).sum(-1)
        y = (rel * q["E2"][arc]).sum(-1)
        z = np.sqrt(np.maximum((rel * rel).sum(-1) - x ** 2 - y ** 2, 0.0))
        r, turn = q["R"][arc], q["L"][arc] / q["R"][arc]               # every blend turns less than 180°
        inside = np.mod(np.arctan2(y, x), 2.0 * np.pi) <= turn
        ends = np.minimum(np.sqrt((x - r) ** 2 + y ** 2 + z ** 2),
                          np.sqrt((x - r * np.cos(turn)) ** 2 + (y - r * np.sin(turn)) ** 2 + z ** 2))
        to_arc = np.where(inside, np.hypot(np.hypot(x, y) - r, z), ends)
        return np.minimum(to_line.min(axis=-1), to_arc.min(axis=-1))


def from_environment(path, start_tip=None):
    """The path of an environment's ``[path]`` section.

    Parameters
    ----------
    path : alcpso.schema.Path or alcpso.schema.Segments
        The validated section.
    start_tip : array_like, optional
        The tip at the robot's start configuration (mm): a circle in space starts where it projects
        onto the circle, and so does a planar circle without ``start_angle_deg``.

    Returns
    -------
    CirclePath, SpaceCircle or Polyline

    Examples
    --------
    >>> from alcpso import environment, paths
    >>> p = paths.from_environment(environment.load().path)
    >>> round(p.length_mm, 3), p.plan_times().size
    (2513.274, 7)
    """
    if isinstance(path, schema.Segments):
        try:
            return Polyline(path.points_mm, path.ramp_mm, path.ramp_time_s, path.plan_points,
                            path.corner_radius_mm)
        except ValueError as e:
            raise InputError(f"[path] {e}") from None
    if len(path.center_mm) == 3:
        if start_tip is None:
            raise ValueError("a circle in space starts where the start tip projects onto it: give start_tip")
        try:
            return SpaceCircle(tuple(path.center_mm), tuple(path.normal), path.radius_mm, path.turn_deg,
                               path.ramp_deg, path.ramp_time_s, path.plan_points,
                               tuple(float(v) for v in np.asarray(start_tip)))
        except ValueError as e:
            raise InputError(f"[path] {e}") from None
    if path.start_angle_deg is None:
        if start_tip is None:
            raise ValueError("[path] has no start_angle_deg: give start_tip to start where it projects")
        d = np.asarray(start_tip, dtype=float) - np.asarray(path.center_mm)
        if np.hypot(*d) < 1e-9 * max(1.0, path.radius_mm):
            raise InputError("[path] the start tip is the circle's centre: its projection onto the circle, "
                             "where the path starts, is not defined (give start_angle_deg)")
        path = replace(path, start_angle_deg=float(np.rad2deg(np.arctan2(d[1], d[0]))))
    return CirclePath.from_environment(path)
