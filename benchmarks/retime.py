"""`alcpso retime` of a planner's joint path, as a MoveIt user would run it, beside toppra and ruckig.

The path: the Panda's 50 plan points around the rectangle of ``panda_rectangle`` (7 joints, radians, a CSV
with the joint names), the shipped Panda URDF with inertias, and MoveIt's ``joint_limits.yaml`` with
Franka's published velocity, acceleration and jerk limits. Written to a temporary folder, then:

1. ``alcpso retime --path path.csv --urdf panda.urdf --joint-limits joint_limits.yaml --json`` in a fresh
   process, median of --reps runs (after one run that fills Python's bytecode cache and the compiled
   torque function's, as a user's second command finds them; this machine's PYTHONDONTWRITEBYTECODE is
   left out of the command's environment, as a user does not set it);
2. our answer, toppra (velocity and acceleration, no jerk limit) and ruckig (jerk-limited, stops at every
   waypoint) on the same waypoints and limits, each sampled at 1 kHz: total time, the worst ratio to each
   limit and the samples over the jerk limit.

Usage: ``python benchmarks/retime.py [--out reports/retime.md] [--reps 5] [--points 50]``
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from common import command_runs, load_average, log, machine

from alcpso.base import outputs, resources
from alcpso.models.samples import check_trajectory
from alcpso.report import controller
from alcpso.task import problems
from alcpso.task.problem import TimeJerkProblem
from alcpso.task.waypoints import plan_points

ROOT = Path(__file__).resolve().parents[1]
NAMES = [f"panda_joint{j + 1}" for j in range(7)]
# Franka Emika's published limits (rad/s, rad/s^2, rad/s^3), as MoveIt's panda_moveit_config states them
FRANKA = {"velocity": [2.175] * 4 + [2.61] * 3, "acceleration": [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0],
          "jerk": [7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0]}


def write_inputs(folder: Path, points: int) -> None:
    env = problems.task("panda_rectangle")
    env = env.with_changes(path=replace(env.path, plan_points=points, deviation_mm=None))
    W = np.deg2rad(plan_points(env))
    rows = [",".join(NAMES)] + [",".join(f"{x:.17g}" for x in W[:, k]) for k in range(W.shape[1])]
    (folder / "path.csv").write_text("\n".join(rows) + "\n")
    lines = ["joint_limits:"]
    for j, name in enumerate(NAMES):
        lines.append(f"  {name}:")
        for kind, values in FRANKA.items():
            lines += [f"    has_{kind}_limits: true", f"    max_{kind}: {values[j]}"]
    (folder / "joint_limits.yaml").write_text("\n".join(lines) + "\n")
    (folder / "panda.urdf").write_bytes(resources.data("robots", "panda_inertial.urdf").read_bytes())


def command(folder: Path, reps: int) -> tuple[list[float], dict]:
    """``alcpso retime`` on the inputs in ``folder``: each run's wall time and the last answer."""
    try:
        runs = command_runs(["retime", "--path", "path.csv", "--urdf", "panda.urdf", "--joint-limits",
                             "joint_limits.yaml", "--json"], reps, cwd=folder)
    except RuntimeError as e:
        raise SystemExit(f"alcpso retime failed: {e}") from None
    return [w for w, _ in runs], runs[-1][1]


def peers_at_1khz(folder: Path, h) -> list[dict]:
    from alcpso.cli import retime

    env = retime.task(argparse.Namespace(path=str(folder / "path.csv"), urdf=str(folder / "panda.urdf"),
                                         joint_limits=str(folder / "joint_limits.yaml"), max_time=None))
    p = TimeJerkProblem.from_environment(env)
    trajectories = {"alcpso retime (K_T = 1)": p.trajectory(np.asarray(h)),
                    **controller.peer_trajectories(p.waypoints, env.limits, grid=1000, log=log)}
    rows = []
    for label, traj in trajectories.items():
        check = check_trajectory(traj, env.limits, 1000.0)
        _, s = traj.sample(1000.0)
        over = int((np.abs(s["jerk"]) > np.asarray(env.limits.jerk_deg_s3) * (1 + 1e-9)).any(axis=1).sum())
        rows.append({"label": label, "T": traj.duration, "v": float(check.ratio["velocity"].max()),
                     "a": float(check.ratio["acceleration"].max()), "j": float(check.ratio["jerk"].max()),
                     "over": over, "samples": len(s["jerk"])})
    return rows


def report(walls, out, rows, argv, points) -> str:
    facts = "; ".join(f"{k} {v}" for k, v in machine().items())
    ours = rows[0]["T"]
    lines = ["# alcpso retime beside toppra and ruckig", "",
             f"`python benchmarks/retime.py {' '.join(argv)}`, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; "
             f"load average {load_average()}; {facts}.", "",
             f"A {points}-waypoint path of the Panda (7 joints) around the rectangle of `panda_rectangle`, its URDF, "
             "and Franka's published limits in MoveIt's joint_limits.yaml.", "",
             "## 1. The command, from start to answer", "",
             f"`alcpso retime --path path.csv --urdf panda.urdf --joint-limits joint_limits.yaml --json`: median "
             f"{statistics.median(walls):.3f} s of {len(walls)} runs (min {min(walls):.3f}, max {max(walls):.3f}); "
             f"its own `wall_s` {out['wall_s']:.3f} s; {out['message']}; max violation {out['max_violation']:.1e}.",
             "", "## 2. The same waypoints and limits, sampled at 1 kHz", "",
             "Ratios are the worst sample over its limit (the jerk also counts the acceleration's change between "
             "samples); toppra knows no jerk limit, ruckig's community version stops at every waypoint.", "",
             "| trajectory | total time s | vs ours | v/limit | a/limit | jerk/limit | samples over the jerk limit |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['label']} | {r['T']:.4f} | {100 * (r['T'] / ours - 1):+.2f} % | {r['v']:.3f} | "
                     f"{r['a']:.3f} | {r['j']:.3f} | {r['over']} of {r['samples']} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "reports" / "retime.md"))
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--points", type=int, default=50)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        write_inputs(folder, args.points)
        log("retime: the command")
        walls, out = command(folder, args.reps)
        log("retime: the peers at 1 kHz")
        rows = peers_at_1khz(folder, out["h"])
    text = report(walls, out, rows, argv, args.points)
    outputs.write_text(args.out, text)
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
