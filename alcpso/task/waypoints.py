"""The plan points of an environment: the joint angles where the tip passes equally spaced points of
its path, from the IK (cached per task, so that a study's runs of one task share one IK), or its
``[waypoints]`` table as given."""

from __future__ import annotations

import numpy as np

from .. import schema
from ..base.errors import InputError
from ..models import paths, robot
from .ik import ik_reader, solve_ik


def task_of(env: schema.Environment):
    """The arm and the path of an environment with [robot] and [path].

    Parameters
    ----------
    env : alcpso.schema.Environment

    Returns
    -------
    (arm, path)
        ``robot.from_environment(env.robot)`` and ``paths.from_environment(env.path, start tip)``.

    Examples
    --------
    >>> from alcpso.task import environment, waypoints
    >>> arm, path = waypoints.task_of(environment.load())
    >>> arm.joints, path.dimension
    (3, 2)
    """
    if env.robot is None or env.path is None:
        raise InputError(f"{env.source}: plan points from the inverse kinematics need the sections "
                         "[robot] and [path]")
    try:
        arm = robot.from_environment(env.robot)
        tip = arm.forward(np.deg2rad(np.asarray(env.robot.start_deg)))
        return arm, paths.from_environment(env.path, tip)
    except InputError as e:
        raise InputError(f"{env.source}: {e}") from None


_SOLVED: dict = {}           # environment -> (times, plan points): a study's runs of one task share one IK
_SOLVED_MAX = 32


def path_plan_points(env: schema.Environment, parameters=None) -> tuple[np.ndarray, np.ndarray]:
    """The plan times (s) and the IK's plan points (joints, points) in degrees along the path.

    ``parameters`` (increasing values of the path parameter u, both ends included) places the plan
    points there instead of equally spaced: the refinement of ``alcpso.solvers.tolerance``. The integration's
    steps do not depend on the times it is read at, so a point keeps its joints when others are added.

    The equally spaced plan points are kept per process for the last few environments (they are frozen
    and hashable): the IK is deterministic, and a worker running many runs of one task otherwise solved
    it, and printed its progress, once per run.
    """
    if parameters is None:
        try:
            times, q = _SOLVED[env]
            return times.copy(), q.copy()
        except (KeyError, TypeError):
            pass
    arm, path = task_of(env)
    if parameters is None:
        times = path.plan_times()
    else:
        times = parameter_times(path, parameters)
    try:
        q = solve_ik(arm, env.robot.start_deg, path, env.ik, times, ranges=env.limits.position_deg).T
    except InputError as e:
        raise InputError(f"{env.source}: {e}") from None
    q = closed(env, path, q)
    if parameters is not None:
        return times, q
    try:
        if len(_SOLVED) >= _SOLVED_MAX:
            _SOLVED.pop(next(iter(_SOLVED)))
        _SOLVED[env] = (times.copy(), q.copy())
    except TypeError:                    # an environment that does not hash: not kept
        pass
    return times, q


def parameter_times(path, parameters) -> np.ndarray:
    """The times the path's law reaches the values ``parameters`` of u, the ends exact."""
    times = path.times_at(np.asarray(parameters, dtype=float))
    times[0], times[-1] = 0.0, path.duration
    return times


def path_reader(env: schema.Environment):
    """The IK of an environment integrated once over its whole path: a function of plan parameters
    (values of u, both ends included) giving the plan points (joints, points) in degrees."""
    arm, path = task_of(env)
    try:
        read = ik_reader(arm, env.robot.start_deg, path, env.ik, [path.duration], ranges=env.limits.position_deg)
    except InputError as e:
        raise InputError(f"{env.source}: {e}") from None

    def plan(parameters) -> np.ndarray:
        try:
            return closed(env, path, read(parameter_times(path, parameters)).T)
        except InputError as e:
            raise InputError(f"{env.source}: {e}") from None

    return plan


def closed(env: schema.Environment, path, q: np.ndarray) -> np.ndarray:
    """The plan points (joints, points) with the last one the first, joints and all, where ``[path]
    close_in_start`` asks for it; a path that does not end where it starts is refused."""
    if not env.path.close_in_start:
        return q
    gap = float(np.linalg.norm(path.position(path.duration) - path.position(0.0)))
    if gap > env.ik.tolerance_mm:
        raise InputError(f"{env.source}: [path] close_in_start needs a closed path, and this one ends {gap:.4g} mm "
                         f"from its start (more than [ik] tolerance_mm = {env.ik.tolerance_mm:g})")
    q = q.copy()
    q[:, -1] = q[:, 0]
    return q


def plan_points(env: schema.Environment) -> np.ndarray:
    """Plan points (joints, points) in degrees: the environment's table, or the IK along its path."""
    if env.waypoints.source == "table":
        return np.asarray(env.waypoints.joints_deg, dtype=float)
    return path_plan_points(env)[1]
