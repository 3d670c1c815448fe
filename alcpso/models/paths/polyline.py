"""A line or a polyline through points, its corners blended by arcs of one radius."""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from .timelaw import _TimeLaw, check_segment_ramps


def arc_lengths(points) -> np.ndarray:
    """The arc length at each point of a polyline (0 at the first), mm."""
    p = np.asarray(points, dtype=float)
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])


def zero_segment(points) -> int | None:
    """The index k of the first segment from point k to k + 1 of zero length, or None."""
    p = np.asarray(points, dtype=float)
    same = np.all(p[1:] == p[:-1], axis=1)
    return int(np.argmax(same)) if same.any() else None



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
        object.__setattr__(self, "_ends", self._pieces["s"].tolist())      # for ``target``'s bisection
        object.__setattr__(self, "_ends_r", self._pieces["R"].tolist())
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

    def corners(self) -> np.ndarray:
        """The arc lengths where pieces meet: the sharp corners, and the ends of every blend."""
        return self._s[1:-1].copy()

    def target(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``position(t)`` and ``velocity(t)`` at one time, on the one piece there (``point`` and
        ``tangent`` evaluate every branch for arrays; this runs at every step of the IK)."""
        u, rate = self._law_at(float(t))
        ends = self._pieces["s"]
        k = min(max(bisect.bisect_right(self._ends, u) - 1, 0), len(self._ends) - 2)
        sig = u - self._ends[k]
        q = self._pieces
        r = self._ends_r[k]
        if r > 0:
            phi = sig / r
            c, s_ = math.cos(phi), math.sin(phi)
            return q["C"][k] + r * (c * q["E1"][k] + s_ * q["E2"][k]), rate * (-s_ * q["E1"][k] + c * q["E2"][k])
        ab = q["B"][k] - q["A"][k]
        length = ends[k + 1] - ends[k]
        return q["A"][k] + (min(max(sig, 0.0), length) / length) * ab, (rate / length) * ab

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


