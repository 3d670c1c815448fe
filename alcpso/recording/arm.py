"""The arm in a recording: one drawing for a planar arm (2D) and a spatial one (3D).

Every arm is drawn as sticks: its joints, the links between them, the tip and its trace, the
desired path, the tip at the plan points and at every knot. The same entities serve both
dimensions; only the archetypes (``Points2D`` or ``Points3D``, ...) and the sizes differ. A planar
arm's sizes are millimetres, a spatial arm's a fraction of its extent. In 2D, a static mirror on
``/arm`` flips y for display only (rerun draws y downwards, rerun-io/rerun#1387). A URDF arm also
gets its links' visual geometry (``alcpso.recording.visuals``), so that it looks like the robot.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .visuals import log_visuals

if TYPE_CHECKING:  # pragma: no cover
    from ..schema import Environment
    from ..task.problem import TimeJerkProblem

# What the two dimensions differ in: the archetypes, and each entity's radius, in mm for a planar
# arm and as a multiple of 1 % of a spatial arm's extent.
_RADII = {2: {"links": 25.0, "joints": 45.0, "tip": 40.0, "trace": 8.0, "path": 6.0, "plan_points": 35.0,
              "knots": 20.0},
          3: {"links": 1.0, "joints": 1.8, "tip": 1.6, "trace": 0.3, "path": 0.25, "plan_points": 1.4,
              "knots": 0.8}}
LINKS, JOINTS, TIP, PATH = (90, 90, 90), (40, 40, 40), (214, 39, 40), (31, 119, 180)
KNOT, VIRTUAL_KNOT = (44, 160, 44), (150, 150, 150)


def virtual_knots(n_knots: int) -> set[int]:
    """Knots 2 and n (1-based) are the virtual knots of the spline (docs/formulation.md)."""
    return {1, n_knots - 2} if n_knots >= 4 else set()


def points(a, label: str, dim: int | None = 2) -> np.ndarray:
    """``a`` as finite (M, dim) points in mm, or a ValueError naming ``label``."""
    a = np.asarray(a, dtype=float)
    dims = (2, 3) if dim is None else (dim,)
    if a.ndim != 2 or a.shape[1] not in dims or not np.all(np.isfinite(a)):
        want = " or ".join(f"(M, {d})" for d in dims)
        raise ValueError(f"{label} must be finite points of shape {want} in mm, got shape {a.shape}")
    return a


def scene(problem: TimeJerkProblem, env: Environment | None) -> dict[str, Any]:
    """The arm, its desired path and the tip at the plan points, when the environment has a robot."""
    if env is None or env.robot is None:
        return {}
    from ..models import paths, robot

    arm = robot.from_environment(env.robot)
    out: dict[str, Any] = {"arm": arm,
                           "plan_points_xy": arm.forward(np.deg2rad(np.asarray(problem.waypoints).T))}
    if env.path is not None:
        path = paths.from_environment(env.path, arm.forward(np.deg2rad(np.asarray(env.robot.start_deg))))
        if isinstance(path, paths.CirclePath):      # as drawn before there were other paths
            out["path_xy"] = path.position(np.linspace(0.0, path.duration, 721))
        else:
            out["path_xy"] = path.dense(721)
    return out


def log_arm(rr, rec, trajectory, arm, t, index, path_xy, plan_points_xy) -> None:
    """The arm at every sample time ``t`` (``index``, its time column), and the static scene.

    In the arm's own frame, mm: ``/arm/links``, ``/arm/joints``, ``/arm/tip`` and ``/arm/trace`` over
    time; ``/arm/path``, ``/arm/plan_points`` and ``/arm/knots`` static; a URDF arm's visual geometry
    under ``/arm/visuals`` (``alcpso.recording.visuals``).
    """
    dim = arm.dimension
    Points, Strips = (rr.Points2D, rr.LineStrips2D) if dim == 2 else (rr.Points3D, rr.LineStrips3D)
    q = np.deg2rad(trajectory(t, 0))
    chain = arm.joint_positions(q)                                    # (T, L + 1, dim) mm
    T, L = chain.shape[0], arm.joints
    if dim == 2:
        radius = _RADII[2]
        rec.log("arm", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True, strict=True)
    else:
        r = 0.01 * (float(np.ptp(chain.reshape(-1, 3), axis=0).max()) or 1.0)   # relative to the arm's size
        radius = {k: v * r for k, v in _RADII[3].items()}

    def moving(entity, kind, color, columns, lengths=None):
        rec.log(f"arm/{entity}", kind.from_fields(colors=[color], radii=[radius[entity]]), static=True,
                strict=True)
        rec.send_columns(f"arm/{entity}", index, columns if lengths is None else columns.partition(lengths),
                         strict=True)

    moving("links", Strips, LINKS, Strips.columns(strips=list(chain)), [1] * T)
    moving("joints", Points, JOINTS, Points.columns(positions=chain[:, :L].reshape(-1, dim)), [L] * T)
    tip = chain[:, -1]
    moving("tip", Points, TIP, Points.columns(positions=tip))
    segments = np.stack([np.concatenate([tip[:1], tip[:-1]]), tip], axis=1)   # (T, 2, dim)
    moving("trace", Strips, TIP, Strips.columns(strips=list(segments)), [1] * T)
    if path_xy is not None:
        rec.log("arm/path", Strips([np.asarray(path_xy, dtype=float)], colors=[PATH], radii=[radius["path"]]),
                static=True, strict=True)
    if plan_points_xy is not None:
        p = np.asarray(plan_points_xy, dtype=float)
        rec.log("arm/plan_points", Points(p, colors=[PATH], radii=[radius["plan_points"]],
                                          labels=[f"P{k + 1}" for k in range(len(p))]),
                static=True, strict=True)
    knots = arm.forward(np.deg2rad(np.asarray(trajectory.knot_positions).T))
    virtual = virtual_knots(len(knots))
    rec.log("arm/knots", Points(knots, radii=[radius["knots"]],
                                colors=[VIRTUAL_KNOT if i in virtual else KNOT for i in range(len(knots))],
                                labels=[f"k{i + 1}{'*' if i in virtual else ''}" for i in range(len(knots))],
                                show_labels=False),
            static=True, strict=True)
    if hasattr(arm, "link_placements"):                              # a URDF arm: its links' geometry too
        log_visuals(rr, rec, arm, q, index)


def bounds(trajectory, t, arm, path_xy,
           plan_points_xy) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """x and y range of everything the arm view draws, with a margin; y symmetric, so the range
    is right whether or not the mirror on /arm is applied. None in 3D (the 3D view frames itself)."""
    if arm is None or arm.dimension != 2:
        return None
    pts = [arm.joint_positions(np.deg2rad(trajectory(t, 0))).reshape(-1, 2)]
    pts += [np.asarray(p, dtype=float).reshape(-1, 2) for p in (path_xy, plan_points_xy) if p is not None]
    pts = np.concatenate(pts)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    m = 0.08 * float(np.max(hi - lo)) + 1.0
    y = float(np.max(np.abs(pts[:, 1]))) + m
    return (float(lo[0]) - m, float(hi[0]) + m), (-y, y)
