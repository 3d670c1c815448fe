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

from dataclasses import replace

import numpy as np

from ... import schema
from ...base.errors import InputError
from .circles import CirclePath, SpaceCircle
from .polyline import Polyline, arc_lengths, check_corner_radius, corner_offsets, zero_segment
from .timelaw import check_arc_ramps, check_segment_ramps

__all__ = ["CirclePath", "Polyline", "SpaceCircle", "arc_lengths", "check_arc_ramps", "check_corner_radius",
           "check_segment_ramps", "corner_offsets", "from_environment", "zero_segment"]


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
    >>> from alcpso.models import paths
    >>> from alcpso.task import environment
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
