"""The tolerance keys of ``[path]`` (``deviation_mm``, ``max_plan_points``, ``orientation_deviation_deg``):
their rules across sections, for the file's reader and for the command line's override."""

from __future__ import annotations

import numbers
from dataclasses import replace

from ...base.errors import InputError
from ...schema import (
    DEFAULT_MAX_PLAN_POINTS,
    MAX_MAGNITUDE,
    MAX_PLAN_POINTS,
    MIN_H,
    Environment,
    IKSettings,
    Path,
    Segments,
    Waypoints,
)

__all__ = ["check_budget_used", "check_tolerance", "with_deviation"]


def check_tolerance(where: str, path: Path | Segments, ik: IKSettings, waypoints: Waypoints,
                    label: str = "[path] deviation_mm") -> Path | Segments:
    """The tolerance keys of [path] checked against each other and the task; ``max_plan_points``
    filled in when a tolerance is given. ``label`` is what a bad ``deviation_mm`` is called."""
    d, o = path.deviation_mm, path.orientation_deviation_deg
    if d is not None and not (isinstance(d, numbers.Real) and 0 < d <= MAX_MAGNITUDE):
        raise InputError(f"{where}: {label} must be a number in (0, {MAX_MAGNITUDE:g}] mm, got {d!r}")
    if d is None and o is None:
        return path                  # max_plan_points alone: a budget for --deviation-mm (check_budget_used)
    what = label if d is not None else "[path] orientation_deviation_deg"
    if waypoints.source == "table" and (d is not None or o is not None):
        raise InputError(f"{where}: {what} needs [waypoints] source = \"ik\": with source = \"table\" "
                         "the plan points are given and there is no path to add plan points along")
    if d is not None and d < ik.tolerance_mm:
        raise InputError(f"{where}: {label} = {d:g} mm cannot be met: it is below [ik] tolerance_mm = "
                         f"{ik.tolerance_mm:g} mm, the error the IK's own plan points are allowed (lower "
                         "tolerance_mm to at most deviation_mm)")
    if o is not None and ik.task != "pose":
        raise InputError(f"{where}: [path] orientation_deviation_deg needs [ik] task = \"pose\" (with "
                         "task = \"position\" the tool's orientation is not held)")
    most = DEFAULT_MAX_PLAN_POINTS if path.max_plan_points is None else path.max_plan_points
    most = max(most, path.plan_points) if path.max_plan_points is None else most
    if most < path.plan_points:
        raise InputError(f"{where}: [path] max_plan_points ({most}) must be at least plan_points "
                         f"({path.plan_points}), where the refinement starts")
    if most > MAX_PLAN_POINTS:
        key = "max_plan_points" if path.max_plan_points is not None else "plan_points"
        raise InputError(f"{where}: [path] {key} must be at most {MAX_PLAN_POINTS} for a refinement to start "
                         f"from (the solver's problem grows with it and T_m / n must stay above {MIN_H:g} s), "
                         f"got {most}")
    return replace(path, max_plan_points=most)


def check_budget_used(env: Environment) -> None:
    """A ``[path] max_plan_points`` that no refinement will use is a mistake worth one line: it is the
    budget of the refinement that deviation_mm or orientation_deviation_deg asks for."""
    path = env.path
    if (path is not None and getattr(path, "max_plan_points", None) is not None and path.deviation_mm is None
            and path.orientation_deviation_deg is None):
        raise InputError(f"{env.source}: [path] max_plan_points is the budget of the refinement that deviation_mm "
                         "or orientation_deviation_deg asks for, and neither is given; give one (or "
                         "--deviation-mm), or remove max_plan_points")


def with_deviation(env: Environment, deviation_mm: float, label: str = "deviation_mm") -> Environment:
    """``env`` with ``[path] deviation_mm`` replaced (the CLI's override), checked as the file's is.

    Parameters
    ----------
    env : Environment
    deviation_mm : float
        The tolerance, mm.
    label : str
        The name a bad value is reported under (the CLI passes its flag).

    Returns
    -------
    Environment

    Examples
    --------
    >>> from alcpso.base import resources
    >>> from alcpso.task import environment
    >>> env = with_deviation(environment.load(resources.data("problems", "circle_13.toml")), 0.5)
    >>> env.path.deviation_mm, env.path.max_plan_points
    (0.5, 400)
    """
    if env.robot is None or env.path is None:
        raise InputError(f"{env.source}: {label} needs a task with [robot] and [path] (a tool on a path); "
                         "this one has plan points only")
    if isinstance(deviation_mm, bool) or not isinstance(deviation_mm, numbers.Real):
        raise InputError(f"{label} must be a finite number > 0, got {deviation_mm!r}")
    path = replace(env.path, deviation_mm=float(deviation_mm))
    return env.with_changes(path=check_tolerance(env.source, path, env.ik, env.waypoints, label))
