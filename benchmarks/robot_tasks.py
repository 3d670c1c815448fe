"""Robot tasks, side by side in one run: the command from start to answer, solves warm in one process, and
dense torque-limited paths, beside the peers a user would pick instead.

Sections (every answer re-judged by ``problem.evaluate``: feasible means max violation <= 1e-7, torques
bounded between samples and checked again at 1 kHz where the samples cannot vouch):

1. ``alcpso solve --env TASK --kt K --json`` as a user runs it (a fresh process: imports, the IK, the
   problem, the solve), median of --reps runs, its ``wall_s`` beside the command's time; for every task
   with dynamics in ``--cli-tasks``.
2. Warm in one process, median of 5: ``recommended`` (the default) and ``sqp`` (dense SLSQP from the
   uniform start) on the suite's small and mid-size tasks, beside toppra at 100 grid points (velocity and
   acceleration, and torque where the task has it; toppra knows no jerk limit), with f and the ratio.
3. Dense torque-limited paths: ``ur5_torque`` with n - 1 plan points for each n of --dense, recommended
   beside CasADi + IPOPT written with the same torque samples (``peers.casadi_ipopt``) and dense SLSQP up
   to --sqp-max intervals (the peer up to --casadi-max); f's gap to the best feasible f of the row.

Usage: ``python benchmarks/robot_tasks.py [--out reports/robot_tasks.md] [--reps 3] [--dense 200,1000]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from common import command_runs, load_average, log, machine

from alcpso import peers
from alcpso.base import outputs
from alcpso.solvers import solve
from alcpso.solvers.result import STRICT
from alcpso.task import problems
from alcpso.task.problem import TimeJerkProblem
from alcpso.task.waypoints import plan_points

ROOT = Path(__file__).resolve().parents[1]
CLI_TASKS = ("ur5_torque", "panda_rectangle")
WARM_TASKS = ("paper", "zhao2022_6x6", "ur5_polyline", "random_6x25", "circle_49", "ur5_torque")


def task_file(name: str) -> Path:
    return ROOT / "data" / "problems" / f"{name}.toml"


def cli(name: str, kt: float, reps: int) -> dict:
    """The command from start to answer, median of ``reps`` fresh processes (``common.command_runs``)."""
    try:
        runs = command_runs(["solve", "--env", str(task_file(name)), "--kt", f"{kt:g}", "--json"], reps)
    except RuntimeError as e:
        return {"task": name, "kt": kt, "error": str(e)}
    wall = statistics.median(w for w, _ in runs)
    d = runs[-1][1]
    return {"task": name, "kt": kt, "command_s": wall, "wall_s": statistics.median(r["wall_s"] for _, r in runs),
            "f": d["objective"], "max_violation": d["max_violation"], "nit": d["nit"]}


def warm(name: str, kt: float, reps: int = 5) -> dict:
    env = problems.task(name)
    p = TimeJerkProblem.from_environment(env, k_t=kt)
    row = {"task": name, "kt": kt, "n": p.intervals}
    for method in ("recommended", "sqp"):
        walls = []
        for _ in range(reps):
            t = time.perf_counter()
            r = solve(p, method, env, seed=1)
            walls.append(time.perf_counter() - t)
        row[f"{method}_ms"] = 1e3 * statistics.median(walls)
        row[f"{method}_f"] = r.objective if r.max_violation <= STRICT else float("nan")
    row["toppra_ms"] = toppra_ms(env, p, reps)
    return row


def toppra_ms(env, p, reps) -> float:
    from alcpso.peers import controllers

    if not controllers.available()["toppra"]:
        return float("nan")
    kw = {}
    if p.torque_limited:
        kw = {"dynamics": p.dynamics, "torque_nm": p.limits.torque_nm}
    walls = []
    for _ in range(reps):
        t = time.perf_counter()
        controllers.toppra_trajectory(p.waypoints, env.limits, grid=100, **kw)
        walls.append(time.perf_counter() - t)
    return 1e3 * statistics.median(walls)


def dense(n: int, kts, sqp_max: int, casadi_max: int) -> list[dict]:
    env = problems.task("ur5_torque")
    env = env.with_plan_points(n - 1)
    W = plan_points(env)
    rows = []
    for kt in kts:
        p = TimeJerkProblem.from_environment(env, k_t=kt, waypoints=W)
        row = {"n": n, "kt": kt}
        for solver in ("recommended", "casadi", "sqp"):
            if (solver == "sqp" and n > sqp_max) or (solver == "casadi" and n > casadi_max):
                continue
            log(f"dense n = {n}, K_T = {kt:g}: {solver}")
            t = time.perf_counter()
            if solver == "casadi":
                h, _, _ = peers.casadi_ipopt(p)
            else:
                h = solve(p, solver, env, seed=1).h
            row[f"{solver}_s"] = time.perf_counter() - t
            e = p.evaluate(h[None])
            row[f"{solver}_f"], row[f"{solver}_viol"] = float(e.objective[0]), float(e.max_violation[0])
        rows.append(row)
    return rows


def fmt(x, spec=".3g") -> str:
    return "-" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, spec)


def report(cli_rows, warm_rows, dense_rows, argv) -> str:
    facts = "; ".join(f"{k} {v}" for k, v in machine().items())
    out = ["# Robot tasks", "", f"`python benchmarks/robot_tasks.py {' '.join(argv)}`, "
           f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; load average {load_average()}; {facts}.", ""]
    out += ["## 1. The command, from start to answer", "",
            "`alcpso solve --env TASK --kt K --json` in a fresh process (imports, IK, problem, solve), median of "
            "the runs; `wall_s` is what the command reports for its own work.", "",
            "| task | K_T | command s | wall_s | f | max violation | iterations |", "|---|---|---|---|---|---|---|"]
    for r in cli_rows:
        if "error" in r:
            out.append(f"| {r['task']} | {r['kt']:g} | failed: {r['error']} | | | | |")
        else:
            out.append(f"| {r['task']} | {r['kt']:g} | {r['command_s']:.2f} | {r['wall_s']:.2f} | {r['f']:.8g} | "
                       f"{r['max_violation']:.1e} | {r['nit']} |")
    out += ["", "## 2. Warm in one process (median of 5)", "",
            "toppra at 100 grid points: velocity and acceleration (and torque where the task has it), no jerk "
            "limit, so its time is a lower bound for a jerk-limited answer, not the same answer.", "",
            "| task | n | K_T | recommended ms | sqp ms | recommended / sqp | toppra ms | f (recommended) "
            "| f (sqp) |",
            "|---|---|---|---|---|---|---|---|---|"]
    for r in warm_rows:
        out.append(f"| {r['task']} | {r['n']} | {r['kt']:g} | {r['recommended_ms']:.1f} | {r['sqp_ms']:.1f} | "
                   f"{r['recommended_ms'] / r['sqp_ms']:.2f} | {fmt(r['toppra_ms'], '.1f')} | "
                   f"{fmt(r['recommended_f'], '.10g')} | {fmt(r['sqp_f'], '.10g')} |")
    out += ["", "## 3. Dense torque-limited paths (ur5_torque with n - 1 plan points)", "",
            "gap: f over the least f of the row's feasible answers, minus one; `viol`: max violation of the "
            "exact check.",
            "", "| n | K_T | recommended s | casadi s | ratio | sqp s | f | gap casadi | viol casadi "
            "| gap sqp |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for r in dense_rows:
        fs = [r[f"{s}_f"] for s in ("recommended", "casadi", "sqp") if f"{s}_f" in r and r[f"{s}_viol"] <= STRICT]
        best = min(fs) if fs else float("nan")

        def gap(s, r=r, best=best):
            return r[f"{s}_f"] / best - 1.0 if f"{s}_f" in r else None

        ratio = r["recommended_s"] / r["casadi_s"] if "casadi_s" in r else None
        out.append(f"| {r['n']} | {r['kt']:g} | {r['recommended_s']:.2f} | {fmt(r.get('casadi_s'), '.2f')} | "
                   f"{fmt(ratio, '.2f')} | {fmt(r.get('sqp_s'), '.2f')} | {r['recommended_f']:.8g} | "
                   f"{fmt(gap('casadi'), '+.1e')} | {fmt(r.get('casadi_viol'), '.1e')} | {fmt(gap('sqp'), '+.1e')} |")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "reports" / "robot_tasks.md"))
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--kts", default="1,0.5,0")
    ap.add_argument("--cli-tasks", default=",".join(CLI_TASKS))
    ap.add_argument("--warm-tasks", default=",".join(WARM_TASKS))
    ap.add_argument("--dense", default="200,1000")
    ap.add_argument("--sqp-max", type=int, default=60)
    ap.add_argument("--casadi-max", type=int, default=200,
                    help="largest n for the CasADi peer (its SX build of the torque rows grows with n: 9 s at 14)")
    args = ap.parse_args(argv)
    kts = [float(k) for k in args.kts.split(",")]
    cli_rows, warm_rows, dense_rows = [], [], []
    for name in filter(None, args.cli_tasks.split(",")):
        if not task_file(name).is_file():
            log(f"{name}: no task file, skipped")
            continue
        for kt in kts:
            log(f"command: {name} K_T = {kt:g}")
            cli_rows.append(cli(name, kt, args.reps))
    for name in filter(None, args.warm_tasks.split(",")):
        for kt in kts:
            log(f"warm: {name} K_T = {kt:g}")
            warm_rows.append(warm(name, kt))
    for n in (int(x) for x in args.dense.split(",") if x):
        dense_rows += dense(n, kts, args.sqp_max, args.casadi_max)
    text = report(cli_rows, warm_rows, dense_rows, argv)
    outputs.write_text(args.out, text)
    print(text)
    return 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    sys.exit(main())
