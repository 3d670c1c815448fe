"""Rerun recordings (``.rrd``) of a solved trajectory and of the arm moving along its path.

A recording is for watching a trajectory rather than reading it: the joint series with their limits
on one side, the arm on the other (``alcpso.recording.arm``: in 2D for a planar arm, in 3D for a
spatial one: the same entities with the 3D archetypes, no mirror transform, a 3D view), on one
timeline ``time`` (seconds of the trajectory).
rerun is imported inside the functions only, so ``import alcpso`` stays light.

Entity layout (j = 1..N):

    /{position,velocity,acceleration,jerk}/q{j}   Scalars over ``time`` (deg, deg/s, deg/s², deg/s³)
    /{velocity,acceleration,jerk}/limits/q{j}     Scalars (+limit, -limit) at t = 0 and t = duration
    /position/knots/q{j}                          Scalars at the knot times, drawn as points
    /torque/q{j}, /torque/limits/q{j}             joint torques (N m) and their ± limits, for an arm
                                                  with inertias
    /knots                                        TextLog at every knot time (virtual knots named so)
    /arm                                          static Transform3D: y mirrored, see below
    /arm/links      LineStrips2D over time: base, joints and tip as one polyline (mm)
    /arm/joints     Points2D over time: the revolute joints (base included)
    /arm/tip        Points2D over time: the end effector
    /arm/trace      LineStrips2D over time: one segment per step; the blueprint shows all up to now
    /arm/path       static LineStrips2D: the desired path
    /arm/plan_points static Points2D: the tip at the plan points
    /arm/knots      static Points2D: the tip at every knot (virtual knots included)
    /arm/visuals/{link}     a URDF arm only: Transform3D over time, the link's placement (mm)
    /arm/visuals/{link}/{k} static Transform3D and Boxes3D, Cylinders3D, Ellipsoids3D or Asset3D: its visuals
    /run            static TextDocument (markdown): the run's metadata

Each time series' x axis runs on past the end (``blueprint.LEGEND_MARGIN``), and its legend sits there, at the
top right, so it covers no sample (rerun's default puts it over the first seconds).

Rerun's 2D view draws y downwards (rerun-io/rerun#1387); the data are logged in the robot's own
frame (y up) and a static mirror transform on ``/arm`` flips them for display only.

Same inputs, same content: the recording id is derived from the inputs, no wall-clock timeline is
logged (``log_time`` off, also in the blueprint; ``log_tick`` off; no start-time property), and the
blueprint's view and container ids are derived from their place in the layout. Rerun still stamps
every row and chunk with a time-based id (TUID) and gives the blueprint store a random id, so the
bytes differ from one run to the next; ``content`` reads a file back without those ids, for
comparing recordings.
"""

from __future__ import annotations

import hashlib
import json
import os
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..base.outputs import Target
from .arm import bounds, log_arm, points, scene, virtual_knots
from .blueprint import NAMESPACE, QUANTITIES, TIMELINE, UNITS, blueprint
from .viewer import show as show

if TYPE_CHECKING:  # pragma: no cover
    from ..models.robot import PlanarArm
    from ..models.trajectory import Trajectory
    from ..schema import Environment, Limits
    from ..solvers.result import Result
    from ..task.problem import TimeJerkProblem

APPLICATION_ID = "alcpso"
_PALETTE = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
            (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207))


def record(path: str | os.PathLike | Target, trajectory: Trajectory, *, rate_hz: float,
           limits: Limits | None = None, arm: PlanarArm | None = None,
           path_xy: np.ndarray | None = None, plan_points_xy: np.ndarray | None = None,
           metadata: Mapping[str, Any] | None = None, name: str | None = None,
           recording_id: str | None = None, dynamics=None) -> Path:
    """Write ``trajectory`` sampled at ``rate_hz`` (end included) to an ``.rrd`` file.

    The file is written beside its destination and renamed into place (``alcpso.base.outputs``), so a reader
    never sees half a recording; the same inputs give the same content (see ``content``).

    Parameters
    ----------
    path : path
        The ``.rrd`` file to write (``-``: standard output).
    trajectory : Trajectory
        What to record, e.g. ``problem.trajectory(h)``.
    rate_hz : float
        Samples per second of the joint series and the arm.
    limits : Limits, optional
        Adds the ± lines of velocity, acceleration and jerk.
    arm : optional
        Any model of ``alcpso.models.robot``; adds the arm, in 2D or 3D after its ``dimension``.
    path_xy, plan_points_xy : array, optional
        (M, dimension) mm, the desired path, and (K, dimension) mm, the tip at the plan points; static.
    metadata : mapping, optional
        Name -> value, shown as the ``/run`` text.
    name, recording_id : str, optional
        The recording's name in the viewer, and its id (default: derived from the content).
    dynamics : alcpso.models.dynamics.ArmDynamics, optional
        Adds the joint torques (``/torque``, N m), with their ± limits when ``limits`` has torque_nm.

    Returns
    -------
    Path
        ``path``.

    Examples
    --------
    >>> import alcpso
    >>> from alcpso import recording
    >>> env = alcpso.load()
    >>> problem = alcpso.TimeJerkProblem.from_environment(env, k_t=1.0)
    >>> recording.record("/tmp/initial.rrd", problem.trajectory(problem.uniform_start()), rate_hz=10,
    ...                  limits=env.limits)                                   # doctest: +SKIP
    PosixPath('/tmp/initial.rrd')
    """
    import rerun as rr

    out = path if isinstance(path, Target) else Path(path)     # a Target keeps the option its messages name
    joints = trajectory.joints
    t_ns = _sample_times_ns(trajectory, rate_hz)
    t = t_ns / 1e9                        # exactly the times the file stores, read back
    values = {q: trajectory(t, order) for order, q in enumerate(QUANTITIES)}
    torque = None if dynamics is None else dynamics.torques(values["position"], values["velocity"],
                                                            values["acceleration"])
    metadata = dict(metadata or {})
    if arm is not None and arm.joints != joints:
        raise ValueError(f"the arm has {arm.joints} joints, the trajectory {joints}")
    dim = arm.dimension if arm is not None else None
    path_xy, plan_points_xy = (None if a is None else points(a, label, dim)
                               for a, label in ((path_xy, "path_xy"), (plan_points_xy, "plan_points_xy")))
    if recording_id is None:
        recording_id = str(_content_id(trajectory, t_ns, metadata, limits, arm, path_xy, plan_points_xy))
    name = name or _default_name(metadata)

    from ..base.errors import InputError
    from ..base.outputs import atomic_path
    from .rerun_private import save_with_blueprint

    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id, send_properties=False)
    if not rr.is_enabled(recording=rec):
        raise InputError("rerun logging is disabled (RERUN=off in the environment); unset it to write "
                         f"the recording {getattr(out, 'path', out)}")
    with atomic_path(out) as tmp:
        try:
            rec.set_log_time_enabled(False)
            rec.set_log_tick_enabled(False)
            layout = blueprint(trajectory, joints, arm is not None,
                               bounds(trajectory, t, arm, path_xy, plan_points_xy), spatial=dim == 3,
                               torque=torque is not None)
            save_with_blueprint(rec, tmp, APPLICATION_ID, layout)
            rec.send_recording_name(name)
            index = [rr.TimeColumn(TIMELINE, duration=t_ns.astype("timedelta64[ns]"))]
            for q in QUANTITIES:
                for j in range(joints):
                    entity = f"{q}/q{j + 1}"
                    rec.log(entity, rr.SeriesLines(colors=[_color(j)], names=[f"q{j + 1} [{UNITS[q]}]"],
                                                   widths=[2.0]), static=True, strict=True)
                    rec.send_columns(entity, index, rr.Scalars.columns(scalars=values[q][:, j]),
                                     strict=True)
            if torque is not None:
                for j in range(joints):
                    entity = f"torque/q{j + 1}"
                    rec.log(entity, rr.SeriesLines(colors=[_color(j)], names=[f"q{j + 1} [N m]"], widths=[2.0]),
                            static=True, strict=True)
                    rec.send_columns(entity, index, rr.Scalars.columns(scalars=torque[:, j]), strict=True)
            if limits is not None:
                _log_limits(rr, rec, trajectory, joints, limits, torque is not None)
            _log_knots(rr, rec, trajectory, joints)
            if arm is not None:
                log_arm(rr, rec, trajectory, arm, t, index, path_xy, plan_points_xy)
            rec.log("run", rr.TextDocument(_markdown(metadata, trajectory, rate_hz, len(t)),
                                           media_type=rr.MediaType.MARKDOWN), static=True, strict=True)
            rec.flush()
        finally:
            rec.disconnect()              # closes the file sink (and writes the footer)
    return out if isinstance(out, Path) else out.path


def record_solution(path: str | os.PathLike, problem: TimeJerkProblem, h, env: Environment | None = None,
                    *, rate_hz: float, metadata: Mapping[str, Any] | None = None,
                    name: str | None = None) -> Path:
    """Record the trajectory of interval vector ``h``, with the arm and its path when ``env`` has them.

    For a trajectory that no solver produced (the paper's initial h_i = T_m / n, say); the objective,
    total time and jerk integral are taken from ``problem.evaluate(h)``.
    """
    trajectory = problem.trajectory(h)
    e = problem.evaluate(np.asarray(h, dtype=float)[None, :])
    meta = dict(metadata or {})
    for k, v in {"K_T": problem.k_t, "alpha": problem.alpha, "objective": float(e.objective[0]),
                 "total time [s]": float(e.total_time[0]), "jerk integral": float(e.jerk_integral[0]),
                 "max violation": float(e.max_violation[0]),
                 "h [s]": [float(x) for x in np.ravel(h)]}.items():
        meta.setdefault(k, v)
    return record(path, trajectory, rate_hz=rate_hz, limits=problem.limits, metadata=meta, name=name,
                  dynamics=_dynamics(problem, env), **scene(problem, env))


def record_result(path: str | os.PathLike | Target, problem: TimeJerkProblem, result: Result,
                  env: Environment | None = None, *, rate_hz: float, name: str | None = None) -> Path:
    """Record a solver's result (``alcpso solve --rrd``); the wall time is left out so that the
    same run gives the same recording."""
    meta = {"method": result.method, "K_T": result.k_t, "alpha": result.alpha, "seed": result.seed,
            "objective": result.objective, "total time [s]": result.total_time,
            "jerk integral": result.jerk_integral, "max violation": result.max_violation,
            "feasible": result.feasible, "h [s]": [float(v) for v in result.h],
            "iterations": result.nit, "evaluations": result.nfev, "message": result.message}
    if result.energy is not None:
        meta["energy [N^2 m^2 s]"] = result.energy
    return record(path, problem.trajectory(result.h), rate_hz=rate_hz, limits=problem.limits,
                  metadata=meta, name=name, dynamics=_dynamics(problem, env), **scene(problem, env))


def _dynamics(problem: TimeJerkProblem, env: Environment | None):
    """The problem's dynamics, or the robot's when it has inertias: the torques a recording shows."""
    from ..models.dynamics import maybe

    return maybe(env.robot if env is not None else None, problem.dynamics)


def content(path: str | os.PathLike) -> list[tuple]:
    """Everything in a recording except rerun's own ids: one sorted tuple per chunk.

    (store kind, store, entity path, static, timelines, column names, each column's values as text); the
    row ids (time-based TUIDs), chunk ids and the blueprint store's random id are left out. Two
    recordings of the same run compare equal.
    """
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    out = []
    for store in [*reader.recordings(), *reader.blueprints()]:
        for chunk in reader.stream(store=store):
            batch = chunk.to_record_batch()
            names = [n for n in batch.schema.names if n != "rerun.controls.RowId"]
            columns = tuple(repr(batch.column(n).to_pylist()) for n in names)
            out.append((store.kind, store.application_id if store.kind == "blueprint" else
                        f"{store.application_id}/{store.recording_id}", chunk.entity_path,
                        chunk.is_static, tuple(sorted(chunk.timeline_names)), tuple(names), columns))
    return sorted(out)


# ---------------------------------------------------------------------------------------------


def _sample_times_ns(trajectory: Trajectory, rate_hz: float) -> np.ndarray:
    """The trajectory's sample times as whole nanoseconds (what a duration timeline stores)."""
    t, _ = trajectory.sample(rate_hz)
    t_ns = np.round(t * 1e9).astype(np.int64)
    return np.unique(t_ns)            # rounding could merge the end with the last regular sample


def _content_id(trajectory, t_ns, metadata, limits, arm, path_xy, plan_points_xy) -> uuid.UUID:
    """A recording id that is the same for the same inputs and differs between runs, so that two
    recordings opened together stay two recordings in the viewer."""
    h = hashlib.sha256()
    for a in (trajectory.knot_times, trajectory.knot_positions, t_ns, path_xy, plan_points_xy):
        if a is not None:
            h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    h.update(json.dumps(_jsonable(metadata), sort_keys=True).encode())
    h.update(repr(limits).encode())
    h.update(repr(getattr(arm, "link_lengths_mm", None)).encode())
    if arm is not None and not hasattr(arm, "link_lengths_mm"):     # a spatial arm: its geometry
        h.update(np.ascontiguousarray(arm.joint_positions(np.zeros(arm.joints)), dtype=float).tobytes())
    return uuid.uuid5(NAMESPACE, h.hexdigest())


def _jsonable(v):
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_jsonable(x) for x in v]
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return v.item()
    return v if isinstance(v, (str, int, float, bool)) or v is None else repr(v)


def _default_name(metadata: Mapping[str, Any]) -> str:
    parts = [str(metadata["method"])] if "method" in metadata else []
    parts += [f"K_T={metadata['K_T']:g}"] if "K_T" in metadata else []
    parts += [f"seed={metadata['seed']}"] if metadata.get("seed") is not None else []
    return " ".join(["alcpso", *parts]) if parts else "alcpso trajectory"


def _color(j: int, alpha: int = 255) -> tuple[int, int, int, int]:
    return (*_PALETTE[j % len(_PALETTE)], alpha)


def _log_limits(rr, rec, trajectory, joints: int, limits: Limits, torque: bool = False) -> None:
    """± limit per joint as a two-sample series over the whole duration: a horizontal line."""
    ends = np.array([0, round(trajectory.duration * 1e9)], dtype=np.int64).astype("timedelta64[ns]")
    index = [rr.TimeColumn(TIMELINE, duration=ends)]
    bounds = {"velocity": limits.velocity_deg_s, "acceleration": limits.acceleration_deg_s2,
              "jerk": limits.jerk_deg_s3}
    if torque and limits.torque_nm is not None:
        bounds["torque"] = limits.torque_nm
    for q, values in bounds.items():
        for j in range(joints):
            entity = f"{q}/limits/q{j + 1}"
            v = float(values[j])
            rec.log(entity, rr.SeriesLines(colors=[_color(j, 140)] * 2, widths=[1.0, 1.0],
                                           names=[f"+limit q{j + 1}", f"-limit q{j + 1}"]),
                    static=True, strict=True)
            rec.send_columns(entity, index, rr.Scalars.columns(scalars=np.array([[v, -v], [v, -v]])),
                             strict=True)


def _log_knots(rr, rec, trajectory, joints: int) -> None:
    """The knot times, as points on the position series and as events on the timeline."""
    t_ns = np.round(np.asarray(trajectory.knot_times) * 1e9).astype(np.int64)
    index = [rr.TimeColumn(TIMELINE, duration=t_ns.astype("timedelta64[ns]"))]
    for j in range(joints):
        entity = f"position/knots/q{j + 1}"
        rec.log(entity, rr.SeriesPoints(colors=[_color(j)], names=[f"knots q{j + 1}"], markers=["circle"],
                                        marker_sizes=[4.0]), static=True, strict=True)
        rec.send_columns(entity, index, rr.Scalars.columns(scalars=trajectory.knot_positions[j]),
                         strict=True)
    virtual = virtual_knots(len(t_ns))
    text, plan = [], 0
    for i, t in enumerate(np.asarray(trajectory.knot_times)):
        if i in virtual:
            what = "virtual"
        else:
            plan += 1
            what = f"plan point {plan}"
        text.append(f"knot {i + 1} ({what}) at t = {t:.6g} s")
    rec.send_columns("knots", index, rr.TextLog.columns(text=text, level=["INFO"] * len(text)), strict=True)


def _markdown(metadata: Mapping[str, Any], trajectory, rate_hz: float, samples: int) -> str:
    lines = ["# alcpso run", "", "| | |", "|---|---|"]
    for k, v in metadata.items():
        lines.append(f"| {k} | {_fmt(v)} |")
    lines += [f"| duration [s] | {_fmt(trajectory.duration)} |", f"| knots | {len(trajectory.knot_times)} |",
              f"| samples | {samples} at {_fmt(rate_hz)} Hz |", ""]
    return "\n".join(lines)


def _fmt(v) -> str:
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.10g}"
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v).replace("|", "\\|")
