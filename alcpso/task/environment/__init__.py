"""Reading an experiment environment from TOML: the rules each section's values must follow.

The sections themselves are the dataclasses of ``alcpso.schema``. The embedded default is the
repository's ``environment.toml`` (shipped in the package as a copy). Task sections ([robot], [path],
[waypoints], [limits], [objective]) come from the file read and nothing else, so a file for another
arm never inherits the paper's robot. Settings sections ([ik], [seeds], [alcpso], [penalty], [sqp],
[recommended]) fall back key by key to the embedded default, so the paper's solver settings are
written down once.
"""

from __future__ import annotations

import numbers
import tomllib
from dataclasses import fields, replace
from pathlib import Path as FilePath
from typing import Any

from ...base import resources
from ...base.errors import InputError
from ...models import paths
from ...schema import (
    MAX_MAGNITUDE,
    MIN_H,
    ALCPSOSettings,
    Environment,
    IKSettings,
    Limits,
    Objective,
    Path,
    PenaltySettings,
    RecommendedSettings,
    Robot,
    Seeds,
    Segments,
    SQPSettings,
    Waypoints,
    describe,
)
from . import units
from .limits_section import read_limits
from .path_tolerance import check_budget_used as check_budget_used
from .path_tolerance import check_tolerance
from .path_tolerance import with_deviation as with_deviation
from .robot_section import fit_ik
from .robot_section import robot as read_robot
from .values import check_keys, field_value, integer, need, number, variant, vector


def default_path() -> FilePath:
    """The embedded environment.toml (in a checkout, the one at the repository's root)."""
    return resources.default_environment()


_TASK = {"robot": Robot, "path": Path, "waypoints": Waypoints, "limits": Limits, "objective": Objective}
_SETTINGS = {"ik": IKSettings, "seeds": Seeds, "alcpso": ALCPSOSettings, "penalty": PenaltySettings,
             "sqp": SQPSettings, "recommended": RecommendedSettings}


def load(path: str | FilePath | None = None,
         overrides: dict[str, dict[str, Any]] | None = None) -> Environment:
    """Read and validate an environment file; ``None`` reads the embedded default.

    Parameters
    ----------
    path : path, optional
        A TOML environment file (default: the embedded ``environment.toml``).
    overrides : {section: {key: value}}, optional
        Merged over the file before validation (a small solver budget for tests or a quick run), so
        a bad override fails with the same one-line message as a bad file.

    Returns
    -------
    Environment
        With ``file`` the file read and ``overrides`` a note of what was merged over it.

    Examples
    --------
    >>> import alcpso
    >>> env = alcpso.load(overrides={"alcpso": {"k_max": 20}})
    >>> env.alcpso.k_max, env.joints
    (20, 3)
    >>> env.overrides, env.file == str(default_path())
    ('alcpso.k_max=20', True)
    """
    path = FilePath(path) if path is not None else default_path()
    raw = _read(path)
    defaults = raw if path.resolve() == default_path().resolve() else _read(default_path())
    note = ""
    if overrides:
        if not isinstance(overrides, dict):
            raise InputError(f"overrides must map sections to {{key: value}} tables, got {overrides!r}")
        raw = dict(raw)
        for section, values in overrides.items():
            if not isinstance(values, dict):
                raise InputError(f"overrides: [{section}] must map keys to values, got {values!r}")
            raw[section] = {**raw.get(section, {}), **values}
        note = ", ".join(f"{s}.{k}={v!r}" for s, kv in overrides.items() for k, v in kv.items())
    return from_dict(raw, defaults=defaults, file=path, overrides=note)


def from_dict(raw: dict[str, Any], defaults: dict[str, Any] | None = None, source: str = "<memory>", *,
              file: str | FilePath | None = None, overrides: str = "") -> Environment:
    """Validate a parsed TOML document; settings sections fall back to ``defaults`` key by key.

    ``source`` is what messages call a document built in memory; ``file``, when given, is the file it
    was read from (messages name it instead, and a URDF file is found next to it); ``overrides`` notes
    what was merged over it.
    """
    if defaults is None:
        defaults = _read(default_path())
    file = str(file) if file is not None else None
    where = describe(file, overrides, source)
    system = units.system(where, raw)
    raw = units.from_si(where, raw)                 # the task sections in degrees and millimetres
    unknown = sorted(set(raw) - set(_TASK) - set(_SETTINGS))
    if unknown:
        raise InputError(f"{where}: unknown section [{unknown[0]}] (known: "
                         f"{', '.join(sorted([*_TASK, *_SETTINGS]))})")
    for name in ("waypoints", "limits", "objective"):
        if name not in raw:
            raise InputError(f"{where}: missing section [{name}]")
    for name, value in raw.items():
        if not isinstance(value, dict):
            raise InputError(f"{where}: [{name}] must be a table of keys, got {type(value).__name__}")

    settings = {}
    for name, cls in _SETTINGS.items():
        merged = {**defaults.get(name, {}), **raw.get(name, {})}
        check_keys(where, name, raw.get(name, {}), cls)
        settings[name] = _build(where, name, merged, cls)
    _check_settings(where, settings)

    folder = FilePath(file).parent if file is not None else FilePath.cwd()
    robot = read_robot(where, raw["robot"], folder) if "robot" in raw else None
    path = _path(where, raw["path"]) if "path" in raw else None
    if robot is not None and path is not None and path.dimension != robot.dimension:
        raise InputError(f"{where}: [path] is a path in {path.dimension}D but the {robot.model} robot's tip "
                         f"moves in {robot.dimension}D (planar: 2 coordinates, dh/urdf: 3)")
    waypoints = _waypoints(where, raw["waypoints"])
    if waypoints.source == "ik" and (robot is None or path is None):
        raise InputError(f"{where}: [waypoints] source = \"ik\" needs the sections [robot] and [path]")
    joints = len(waypoints.joints_deg) if waypoints.joints_deg is not None else robot.joints
    if robot is not None and robot.joints != joints:
        raise InputError(f"{where}: [waypoints] joints_deg has {joints} rows but [robot] has "
                         f"{robot.joints} links")
    if path is not None:             # the IK's output and the problem's arrays, before the IK runs
        from ...base.memory import check_count
        from ...schema.task import MAX_COUNT

        check_count(path.plan_points, f"{where}: [path] plan_points", 512 * joints, MAX_COUNT, "plan points")
    limits, objective = read_limits(where, raw["limits"], joints, robot), _objective(where, raw["objective"])
    if objective.k_e > 0 and (robot is None or robot.model != "urdf"):      # as _limits does for torque_nm
        what = "a joint-space task" if robot is None else f"a {robot.model} arm"
        raise InputError(f"{where}: [objective] k_e = {objective.k_e:g} needs a [robot] with inertias "
                         f"(model = \"urdf\"); {what} has none")
    settings["ik"] = fit_ik(where, settings["ik"], raw.get("ik", {}), robot)
    if path is not None:
        path = check_tolerance(where, path, settings["ik"], waypoints)
    return Environment(waypoints=waypoints, limits=limits, objective=objective, robot=robot, path=path,
                       file=file, overrides=overrides, label=source, units=system, **settings)


# ---------------------------------------------------------------------------------------------
# the sections: every message names the file, the section and the key


def _read(path: FilePath) -> dict[str, Any]:
    """The TOML of a regular file of at most MAX_INPUT_BYTES (a device or FIFO is refused, not read);
    a UTF-8 byte order mark, which some editors write, is dropped."""
    from ...base.inputs import read_bytes

    data = read_bytes(path, "environment file")
    try:
        text = data.decode("utf-8").removeprefix("\ufeff")
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: TOML syntax error: {e}") from None
    except UnicodeDecodeError as e:
        raise InputError(f"{path}: not UTF-8 text (byte {e.start}); an environment file is TOML") from None


def settings_with(env: Environment, section: str, changes: dict[str, Any], where: str = "options"):
    """``env``'s settings section ``section`` with ``changes`` on top, checked as a file's would be.

    What ``solve(..., options={...})`` uses: a bad key or value is the same one line, naming ``where``.
    """
    cls = _SETTINGS[section]
    if not isinstance(changes, dict):
        raise InputError(f"{where}: must map [{section}] keys to values, got {type(changes).__name__}")
    check_keys(where, section, changes, cls)
    current = getattr(env, section)
    built = _build(where, section, {**{f.name: getattr(current, f.name) for f in fields(cls)}, **changes}, cls)
    _check_settings(where, {**{n: getattr(env, n) for n in _SETTINGS}, section: built})
    return built


def _build(where: str, section: str, table: dict[str, Any], cls: type):
    """A settings section: each value checked by the rule its schema field declares."""
    need(where, section, table, cls)
    return cls(**{f.name: field_value(where, section, f, table[f.name]) for f in fields(cls)})


def _check_settings(where: str, settings: dict[str, Any]) -> None:
    """A rule across keys, which a solver would otherwise meet only when it runs."""
    for name in ("alcpso", "penalty"):
        s = settings[name]
        if s.c1 + s.c2 <= 4:
            raise InputError(f"{where}: [{name}] c1 + c2 must exceed 4, got {s.c1:g} + {s.c2:g} = "
                             f"{s.c1 + s.c2:g} (the constriction factor 2/|2 - phi - sqrt(phi^2 - 4 phi)| "
                             "needs phi = c1 + c2 > 4)")


_TOLERANCE_KEYS = ("deviation_mm", "max_plan_points", "orientation_deviation_deg")
_PATH_KEYS = {"circle": ("center_mm", "radius_mm", "start_angle_deg", "normal", "turn_deg", "ramp_deg",
                         "ramp_time_s", "plan_points", "close_in_start", *_TOLERANCE_KEYS),
              "line": ("start_mm", "end_mm", "ramp_mm", "ramp_time_s", "plan_points", *_TOLERANCE_KEYS),
              "polyline": ("points_mm", "ramp_mm", "ramp_time_s", "plan_points", "corner_radius_mm",
                           "close_in_start", *_TOLERANCE_KEYS)}
_OPTIONAL = ("start_angle_deg", "normal", "corner_radius_mm", "close_in_start", *_TOLERANCE_KEYS)


def _path(where: str, t: dict[str, Any]) -> Path | Segments:
    """The [path] table read; its geometry is checked by the rules of ``alcpso.models.paths``."""
    kind = variant(where, "path", t, "kind", "circle", _PATH_KEYS, optional=_OPTIONAL)
    plan = integer(where, "path", "plan_points", t["plan_points"], minimum=2)
    ramp_time = number(where, "path", "ramp_time_s", t["ramp_time_s"], positive=True)
    if ramp_time < MIN_H:
        raise InputError(f"{where}: [path] ramp_time_s must be at least {MIN_H:g} s, got {ramp_time:g}")
    p = _segments(where, t, kind, ramp_time, plan) if kind != "circle" else _circle(where, t, ramp_time, plan)
    opt = {}
    for key in ("deviation_mm", "orientation_deviation_deg"):
        if key in t:
            opt[key] = number(where, "path", key, t[key], positive=True)
    if "max_plan_points" in t:
        opt["max_plan_points"] = integer(where, "path", "max_plan_points", t["max_plan_points"], minimum=2)
    if "close_in_start" in t:
        if not isinstance(t["close_in_start"], bool):
            raise InputError(f"{where}: [path] close_in_start must be true or false, got {t['close_in_start']!r}")
        opt["close_in_start"] = t["close_in_start"]
    return replace(p, **opt)


def _geometry(where: str, rule, *args) -> None:
    """A rule of ``alcpso.models.paths`` (the one place it is written), its ValueError named by the file."""
    try:
        rule(*args)
    except ValueError as e:
        raise InputError(f"{where}: [path] {e}") from None


def _segments(where: str, t: dict[str, Any], kind: str, ramp_time: float, plan: int) -> Segments:
    if kind == "line":
        a = vector(where, "path", "start_mm", t["start_mm"])
        b = vector(where, "path", "end_mm", t["end_mm"], length=len(a))
        points, label = (a, b), "start_mm and end_mm"
    else:
        raw = t["points_mm"]
        if not isinstance(raw, list) or len(raw) < 2 or not all(isinstance(r, list) for r in raw):
            raise InputError(f"{where}: [path] points_mm must be a list of at least 2 points "
                             f"[x, y] or [x, y, z], got {raw!r}")
        points = tuple(vector(where, "path", f"points_mm[{i}]", r, length=len(raw[0]))
                       for i, r in enumerate(raw))
        label = "points_mm"
    if len(points[0]) not in (2, 3):
        raise InputError(f"{where}: [path] {label} need 2 (planar) or 3 (spatial) coordinates, "
                         f"got {len(points[0])}")
    i = paths.zero_segment(points)
    if i is not None:
        what = "start_mm and end_mm are equal" if kind == "line" else \
            f"points_mm[{i}] and points_mm[{i + 1}] are equal"
        raise InputError(f"{where}: [path] {what}: a segment of zero length")
    ramp = number(where, "path", "ramp_mm", t["ramp_mm"], positive=True)
    radius = number(where, "path", "corner_radius_mm", t.get("corner_radius_mm", 0.0), nonnegative=True)
    _geometry(where, paths.check_corner_radius, points, radius)
    length = float(paths.Polyline(points, ramp, ramp_time, plan, radius).length_mm) if radius > 0 else \
        float(paths.arc_lengths(points)[-1])
    _geometry(where, paths.check_segment_ramps, ramp, length)
    return Segments(kind, points, ramp, ramp_time, plan, corner_radius_mm=radius)


def _circle(where: str, t: dict[str, Any], ramp_time: float, plan: int) -> Path:
    center = vector(where, "path", "center_mm", t["center_mm"])
    if len(center) not in (2, 3):
        raise InputError(f"{where}: [path] center_mm needs 2 values (a circle in the plane) or 3 (in space, "
                         f"with a normal), got {len(center)}")
    normal = None
    if len(center) == 3:
        if "normal" not in t:
            raise InputError(f"{where}: [path] a circle in space (center_mm with 3 values) needs 'normal'")
        if "start_angle_deg" in t:
            raise InputError(f"{where}: [path] start_angle_deg is for a circle in the plane; in space the "
                             "circle starts where the start configuration's tip projects onto it")
        normal = vector(where, "path", "normal", t["normal"], length=3)
        if not any(normal):
            raise InputError(f"{where}: [path] normal has zero length; it must give the circle's axis")
    elif "normal" in t:
        raise InputError(f"{where}: [path] normal is for a circle in space (center_mm with 3 values)")
    start = (number(where, "path", "start_angle_deg", t["start_angle_deg"])
             if "start_angle_deg" in t else None)
    p = Path(center_mm=center,
             radius_mm=number(where, "path", "radius_mm", t["radius_mm"], positive=True),
             start_angle_deg=start,
             turn_deg=number(where, "path", "turn_deg", t["turn_deg"], positive=True),
             ramp_deg=number(where, "path", "ramp_deg", t["ramp_deg"], positive=True),
             ramp_time_s=ramp_time, plan_points=plan, normal=normal)
    _geometry(where, paths.check_arc_ramps, p.ramp_deg, p.turn_deg)
    return p


END_KEYS = ("start_velocity_deg_s", "start_acceleration_deg_s2", "end_velocity_deg_s", "end_acceleration_deg_s2")


def _waypoints(where: str, t: dict[str, Any]) -> Waypoints:
    """The section; the end states are checked against the joints and the limits by the problem."""
    check_keys(where, "waypoints", t, Waypoints)
    ends = {k: vector(where, "waypoints", k, t[k]) for k in END_KEYS if k in t}
    return replace(_plan_points(where, t), **ends)


def _plan_points(where: str, t: dict[str, Any]) -> Waypoints:
    source = t.get("source", "table")
    if source not in ("table", "ik"):
        raise InputError(f"{where}: [waypoints] source must be \"table\" or \"ik\", got {source!r}")
    rows = t.get("joints_deg")
    if source == "ik":
        if rows is not None:
            raise InputError(f"{where}: [waypoints] joints_deg is given but source = \"ik\" "
                             "computes it; remove one of them")
        return Waypoints("ik", None)
    if rows is None:
        raise InputError(f"{where}: [waypoints] missing key 'joints_deg'")
    if not isinstance(rows, list) or not rows or not all(isinstance(r, list) for r in rows):
        raise InputError(f"{where}: [waypoints] joints_deg must be a list of rows, one per joint")
    out = []
    for j, row in enumerate(rows):
        if len(row) != len(rows[0]):
            raise InputError(f"{where}: [waypoints] joints_deg rows have different lengths "
                             f"(row 1 has {len(rows[0])} points, row {j + 1} has {len(row)})")
        out.append(vector(where, "waypoints", f"joints_deg[{j}]", row))
    if len(out[0]) < 2:
        raise InputError(f"{where}: [waypoints] joints_deg needs at least 2 plan points per joint, "
                         f"got {len(out[0])}")
    return Waypoints("table", tuple(out))


AUTO = "auto"           # [objective] alpha: balanced on the task (``problem.balanced_alpha``)


def _objective(where: str, t: dict[str, Any]) -> Objective:
    need(where, "objective", t, Objective, optional=("k_e", "alpha"))
    alpha = t.get("alpha", AUTO)
    alpha = None if alpha == AUTO else number(where, "objective", "alpha", alpha, nonnegative=True)
    k_e = number(where, "objective", "k_e", t["k_e"], nonnegative=True) if "k_e" in t else 0.0
    k_t = t["k_t"] if isinstance(t["k_t"], list) else [t["k_t"]]
    values = vector(where, "objective", "k_t", k_t, nonnegative=True)
    seen: dict[str, float] = {}
    for v in values:
        check_k_t(v, f"{where}: [objective] k_t")
        label = f"{v:g}"              # what names its files and columns (kt_0.5)
        if label in seen:
            raise InputError(f"{where}: [objective] k_t lists {label} twice ({seen[label]!r} and {v!r} "
                             "name the same runs); give each weighting once")
        seen[label] = v
    return Objective(alpha, values, k_e)


def check_k_t(k_t: float, label: str = "k_t") -> float:
    """A time weighting in [0, 1] (K_J = 1 - K_T); anything else raises InputError naming ``label``."""
    if isinstance(k_t, bool) or not isinstance(k_t, numbers.Real) or not (0.0 <= k_t <= 1.0):
        raise InputError(f"{label} must lie in [0, 1] (K_J = 1 - K_T), got {k_t!r}")
    return float(k_t)


def check_alpha(alpha: float, label: str = "alpha") -> float:
    """The elastic coefficient: a finite number in [0, MAX_MAGNITUDE]."""
    if isinstance(alpha, bool) or not isinstance(alpha, numbers.Real) or not (0.0 <= alpha <= MAX_MAGNITUDE):
        raise InputError(f"{label} must be a number in [0, {MAX_MAGNITUDE:g}], got {alpha!r}")
    return float(alpha)


def check_seed(seed: Any, label: str = "seed") -> int:
    """A seed for numpy.random.default_rng: a whole number >= 0 (a bool or 2.5 is a mistake)."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise InputError(f"{label} must be a whole number >= 0, got {seed!r}")
    return int(seed)
