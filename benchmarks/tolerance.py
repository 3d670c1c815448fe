"""The path within a tolerance: adaptive plan points against equally spaced ones, written to reports/tolerance.md.

    .venv/bin/python benchmarks/tolerance.py [--only NAME[,NAME]] [--bisect 2]

Per task and tolerance D:

- ``alcpso solve --deviation-mm D --json`` run as a user would (a subprocess: imports included): the
  wall time from the command to the answer, the plan points, the total time, the rounds;
- the same refinement in-process, checked by an independent forward kinematics at 1 kHz: the solved
  spline rebuilt by scipy from its knots (clamped), the tip by DH / planar formulas written here (the
  UR5 by Pinocchio called directly), the distance to the curve in closed form;
- equally spaced plan points: the uniform loop of ``alcpso.solvers.tolerance`` (the count grows by at least
  1.25 a round) gives the first count that meets D, then ``--bisect`` halvings between the last count
  that failed and it give the fewest (to that bracket).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from common import load_average, log, machine, table
from scipy.interpolate import CubicSpline

from alcpso.base import outputs
from alcpso.solvers import tolerance
from alcpso.task import environment

ROOT = Path(__file__).resolve().parents[1]
P = ROOT / "data" / "problems"

LINE = """
[path]
kind = "line"
start_mm = [700.0, -250.0, 80.0]
end_mm = [700.0, -50.0, 180.0]
ramp_mm = 30.0
ramp_time_s = 0.5
plan_points = 7
"""

BLEND = "ramp_mm = 100.0\ncorner_radius_mm = 30.0"


def _puma_line() -> str:
    text = (P / "puma560_circle.toml").read_text()
    head, tail = re.split(r"^\[path\]$", text, flags=re.M)
    return head + LINE + "\n[ik]" + re.split(r"^\[ik\]$", tail, flags=re.M)[1]


# name, TOML text, K_T, D (mm), [ik] tolerance_mm, target (s)
CASES = [
    ("paper circle", (P / "circle_13.toml").read_text().replace("plan_points = 13", "plan_points = 7"), 1.0, 0.1,
     None, 10.0),
    ("paper circle", (P / "circle_13.toml").read_text().replace("plan_points = 13", "plan_points = 7"), 0.5, 0.1,
     None, 10.0),
    ("PUMA 560 circle", (P / "puma560_circle.toml").read_text(), 1.0, 0.05, 0.01, 10.0),
    ("PUMA 560 line", _puma_line(), 1.0, 0.05, 0.01, 10.0),
    ("UR5 polyline", (P / "ur5_polyline.toml").read_text().replace("../robots/", str(ROOT / "data/robots") + "/"),
     1.0, 0.1, None, 20.0),
    ("UR5 polyline (30 mm blends)", (P / "ur5_polyline.toml").read_text()
     .replace("../robots/", str(ROOT / "data/robots") + "/").replace("ramp_mm = 100.0", BLEND), 1.0, 0.1, None, 20.0),
]


def with_ik_tolerance(text: str, tol: float | None) -> str:
    if tol is None:
        return text
    if re.search(r"^\[ik\]$", text, flags=re.M):
        return re.sub(r"^\[ik\]$", f"[ik]\ntolerance_mm = {tol}", text, count=1, flags=re.M)
    return text + f"\n[ik]\ntolerance_mm = {tol}\n"


def independent_max_mm(env, r) -> float:
    """The worst tip distance from the path at 1 kHz, by formulas written here."""
    traj = r.problem.trajectory(r.result.h)
    t = np.append(np.arange(0.0, traj.duration, 1e-3), traj.duration)
    q = np.deg2rad(CubicSpline(traj.knot_times, np.asarray(traj.knot_positions).T
                               if np.asarray(traj.knot_positions).shape[0] != len(traj.knot_times)
                               else traj.knot_positions, bc_type="clamped", axis=0)(t))
    rob, path = env.robot, env.path
    if rob.model == "planar":
        c = np.cumsum(q, axis=1)
        L = np.array(rob.link_lengths_mm)
        tip = np.stack([(L * np.cos(c)).sum(1), (L * np.sin(c)).sum(1)], axis=1)
    elif rob.model == "dh":
        T = np.broadcast_to(np.eye(4), (t.size, 4, 4)).copy()
        for j, (a, al, d, off) in enumerate(rob.dh):
            th, al = q[:, j] + np.deg2rad(off), np.deg2rad(al)
            A = np.zeros((t.size, 4, 4))
            A[:, 0] = np.stack([np.cos(th), -np.sin(th) * np.cos(al), np.sin(th) * np.sin(al), a * np.cos(th)], 1)
            A[:, 1] = np.stack([np.sin(th), np.cos(th) * np.cos(al), -np.cos(th) * np.sin(al), a * np.sin(th)], 1)
            A[:, 2, 1], A[:, 2, 2], A[:, 2, 3], A[:, 3, 3] = np.sin(al), np.cos(al), d, 1.0
            T = T @ A
        tip = T[:, :3, 3]
    else:
        import pinocchio as pin

        model = pin.buildModelFromUrdf(rob.urdf)
        data = model.createData()
        fid = model.getFrameId(rob.tip_link)
        tip = np.empty((t.size, 3))
        for i, x in enumerate(q):
            pin.framesForwardKinematics(model, data, x)
            tip[i] = 1000.0 * data.oMf[fid].translation
    if env.path.kind == "circle":
        n = np.array(path.normal, dtype=float) if path.normal is not None else np.array([0.0, 0.0, 1.0])
        n /= np.linalg.norm(n)
        rel = tip - np.array(path.center_mm)
        rel = np.hstack([rel, np.zeros((t.size, 1))]) if rel.shape[1] == 2 else rel
        ax = rel @ n
        return float(np.hypot(np.linalg.norm(rel - ax[:, None] * n, axis=1) - path.radius_mm, ax).max())
    from alcpso.models import paths  # a polyline's blends: the pieces' closed-form distance of alcpso.models.paths

    return float(paths.from_environment(path).distance(tip).max())


def cli_run(file: Path, k_t: float, D: float) -> tuple[float, float, dict, int]:
    """Wall and CPU seconds of the command (CPU: what the machine's other load cannot take), its JSON, its exit."""
    import resource

    c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "alcpso", "solve", "--env", str(file), "--deviation-mm", str(D),
                        "--kt", str(k_t), "--json"], capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
    return wall, cpu, (json.loads(p.stdout) if p.stdout.strip() else {}), p.returncode


def fewest_uniform(env, k_t: float, bisect: int, most: int) -> tuple[int, int, float, float]:
    """(last count failing, first count meeting D, its total time, wall s) of equally spaced plan points,
    at most ``most`` of them (-1: not met within)."""
    t0 = time.perf_counter()
    env = env.with_changes(path=replace(env.path, max_plan_points=max(most, env.path.plan_points)))
    u = tolerance.refine(env, k_t=k_t, placement="uniform", progress=None)
    failed = [r.plan_points for r in u.rounds if r.max_mm > env.path.deviation_mm]
    lo, hi, best_t = (max(failed) if failed else 1), u.plan_points, u.result.total_time
    if not u.met:
        return lo, -1, float("nan"), time.perf_counter() - t0
    for _ in range(bisect):
        if hi - lo <= 1:
            break
        mid = (lo + hi) // 2
        e = env.with_changes(path=replace(env.path, plan_points=mid, max_plan_points=mid))
        r = tolerance.refine(e, k_t=k_t, placement="uniform", progress=None)
        if r.met:
            hi, best_t = mid, r.result.total_time
        else:
            lo = mid
    return lo, hi, best_t, time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="case names separated by ';' (default: all)")
    ap.add_argument("--uniform-max", type=int, default=200, help="max_plan_points of the uniform search (default 200)")
    ap.add_argument("--bisect", type=int, default=2, help="halvings of the uniform bracket (default 2)")
    ap.add_argument("--no-uniform", action="store_true", help="skip the uniform search (the slow part)")
    ap.add_argument("--out", default=str(ROOT / "reports" / "tolerance.md"))
    args = ap.parse_args(argv)
    only = None if args.only is None else set(args.only.split(";"))
    rows, rounds_text = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, text, k_t, D, tol, target) in enumerate(CASES):
            if only is not None and name not in only:
                continue
            f = Path(tmp) / f"case{i}.toml"
            f.write_text(with_ik_tolerance(text, tol))
            log(f"{name}, K_T = {k_t:g}, D = {D:g} mm: the command")
            wall, cpu, out, code = cli_run(f, k_t, D)
            env = environment.with_deviation(environment.load(f), D)
            log(f"{name}: in-process adaptive and the independent check")
            a = tolerance.refine(env, k_t=k_t, progress=None)
            check = independent_max_mm(env, a)
            log(f"{name}: uniform placement")
            lo, hi, u_time, u_wall = (0, 0, float("nan"), float("nan")) if args.no_uniform else \
                fewest_uniform(env, k_t, args.bisect, args.uniform_max)
            rows.append([name, f"{k_t:g}", f"{D:g}", out.get("plan_points", "–"),
                         f"{out.get('total_time', float('nan')):.4f}", f"{check:.4g}",
                         "yes" if code == 0 and check <= D else f"no (exit {code})",
                         f"{wall:.1f}", f"{cpu:.1f}",
                         f"≤ {target:g}: " + ("met" if wall <= target else f"missed by {wall - target:.1f} s"),
                         "not run" if args.no_uniform else
                         f"{hi} (fails at {lo})" if hi > 0 else f"not met ({lo} fails)",
                         f"{u_time:.4f}", f"{u_wall:.1f}"])
            rounds_text.append(f"- {name}, K_T = {k_t:g}, D = {D:g} mm: " + "; ".join(
                f"{r['plan_points']} points → {r['max_deviation_mm']:.3g} mm, T = {r['total_time_s']:.3f} s, "
                f"{r['wall_s']:.2f} s" for r in out.get("refinement", [])))
            log(" | ".join(map(str, rows[-1])))
    m = machine()
    report = "\n".join([
        "# The path within a tolerance: adaptive against equally spaced plan points",
        "",
        "Written by `benchmarks/tolerance.py`. Adaptive: `alcpso solve --deviation-mm D --json` (a subprocess,"
        " the wall time from the command to the answer, imports included). Check: the solved spline rebuilt by"
        " scipy from its knots and a forward kinematics written in the benchmark (UR5: Pinocchio directly), at"
        " 1 kHz. Uniform: the fewest equally spaced plan points meeting D found by growing the count and"
        f" {args.bisect} halvings of the bracket (the count given meets D; the one in brackets fails).",
        "",
        table(["task", "K_T", "D (mm)", "adaptive plan points", "total time (s)", "checked max (mm)",
               "met", "wall (s)", "CPU (s)", "target", "uniform plan points", "uniform total time (s)",
               "uniform search wall (s)"],
              rows),
        "",
        "Rounds of the adaptive command (plan points, max deviation, total time, wall time of the round):",
        "",
        *rounds_text,
        "",
        f"Machine: {m['cpu']}; {m['os']}; Python {m['python']}; numpy {m['numpy']}; load {load_average()}.",
        "",
    ])
    outputs.write_text(args.out, report)
    print(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
