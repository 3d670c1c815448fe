"""``alcpso ik``: a task's plan points from the inverse kinematics."""

from __future__ import annotations

from ..base.errors import InputError
from .common import EXIT_OK, add_env, environment, note_tolerance, table, to_json, units


def add_parser(sub) -> None:
    """The ``ik`` subcommand and its flags."""
    p = sub.add_parser("ik", help="plan points from the inverse kinematics (joints x points, degrees)")
    add_env(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """``alcpso ik``: the plan points of the task from its inverse kinematics."""
    from ..task.waypoints import path_plan_points

    env = environment(args)
    if env.robot is None or env.path is None:
        raise InputError(f"{env.source}: 'alcpso ik' needs the sections [robot] and [path]")
    note_tolerance(env, "ik")
    times, q = path_plan_points(env)
    if args.json:
        print(to_json({"plan_times_s": times.tolist(), "joints_deg": q.tolist(), "units": units(env)}))
    else:
        head = ["joint"] + [f"p{k + 1}" for k in range(q.shape[1])]
        rows = [["t [s]"] + [f"{t:.4f}" for t in times]]
        rows += [[f"q{j + 1}"] + [f"{v:.2f}" for v in q[j]] for j in range(q.shape[0])]
        print("plan points from the inverse kinematics (degrees)")
        print(table([head] + rows))
    return EXIT_OK
