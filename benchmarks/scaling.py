"""Scaling on dense paths: wall time (build and solve), f, exact max violation and gap against n.

Writes reports/scaling.md (or --out) and its rows as CSV beside it (``scaling.csv``, what notebook
14_scaling draws). Tasks: the paper's circle (``data/problems/circle_49.toml``) with n - 1 plan points
from the inverse kinematics, and a random 6-joint task ``alcpso.task.problems.random_task(6, n - 1, seed=1)``,
for each n of --sizes and each K_T of --kts. Solvers, in one run:

- ``recommended``: ``alcpso solve`` without a method (SLSQP below ``large_intervals``, else IPOPT on
  the sparse formulation, every limit exact);
- ``casadi``: ``alcpso.peers.casadi_ipopt``, CasADi + IPOPT with the velocity sampled at 10 points per
  interval, the tool a robotics engineer would write (its build is part of its time, as ours is);
- ``sqp``: ``--method sqp`` (dense SLSQP from the uniform start), up to --sqp-max intervals;
- ``alcpso``: the paper's ALCPSO with its own settings, up to --alcpso-max intervals.

Every answer is re-judged by ``problem.evaluate`` (exact: every knot, every interior velocity peak);
the gap is f over the least f of the exactly feasible answers (max violation <= 1e-7) of the same row,
minus one. Wall times are medians of --reps runs (one run from --one-rep-from intervals on, and for ALCPSO).

Usage: ``python benchmarks/scaling.py [--sizes 8,50,100,200,400,1000] [--kts 1,0.5,0] [--reps 3]``
"""

from __future__ import annotations

import argparse
import csv
import io
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from common import load_average, log, machine

import alcpso
from alcpso import peers
from alcpso.base import outputs
from alcpso.solvers import solve
from alcpso.solvers.result import STRICT
from alcpso.task import problems
from alcpso.task.problem import TimeJerkProblem

ROOT = Path(__file__).resolve().parents[1]
CIRCLE = ROOT / "data" / "problems" / "circle_49.toml"
SOLVERS = ("recommended", "casadi", "sqp", "alcpso")


def task(name: str, n: int):
    """(environment, problem maker) of a task with n intervals."""
    if name == "circle":
        env = alcpso.load(CIRCLE)
        env = env.with_plan_points(n - 1)
    else:
        env = problems.random_task(6, n - 1, seed=1)
    return env, (lambda k_t: TimeJerkProblem.from_environment(env, k_t=k_t))


def one(solver: str, problem: TimeJerkProblem, env) -> tuple[np.ndarray, str]:
    """Run one solver; (h, note)."""
    if solver == "casadi":
        h, nit, note = peers.casadi_ipopt(problem)
        return h, f"{nit} it, {note}"
    r = solve(problem, solver, env, seed=1)
    return r.h, f"{r.nit} it"


def measure(solver, problem, env, reps):
    walls = []
    for _ in range(reps):
        t0 = time.perf_counter()
        h, note = one(solver, problem, env)
        walls.append(time.perf_counter() - t0)
    e = problem.evaluate(np.asarray(h, float)[None])
    return {"wall_s": statistics.median(walls), "objective": float(e.objective[0]),
            "max_violation": float(e.max_violation[0]), "note": note}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="8,50,100,200,400,1000", help="intervals n, comma-separated")
    ap.add_argument("--kts", default="1,0.5,0")
    ap.add_argument("--tasks", default="circle,random")
    ap.add_argument("--solvers", default=",".join(SOLVERS))
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--one-rep-from", type=int, default=1000)
    ap.add_argument("--sqp-max", type=int, default=100, help="largest n for --method sqp")
    ap.add_argument("--alcpso-max", type=int, default=50, help="largest n for the paper's ALCPSO")
    ap.add_argument("--out", default=str(ROOT / "reports" / "scaling.md"))
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    kts = [float(k) for k in args.kts.split(",")]
    solvers = args.solvers.split(",")
    limit = {"sqp": args.sqp_max, "alcpso": args.alcpso_max}
    rows, skipped = [], set()
    for name in args.tasks.split(","):
        for n in sizes:
            env, make = task(name, n)
            for k_t in kts:
                problem = make(k_t)
                reps = 1 if n >= args.one_rep_from else args.reps
                got = []
                for s in solvers:
                    if n > limit.get(s, n):
                        skipped.add((s, limit[s]))
                        continue
                    k = 1 if s == "alcpso" else reps            # seconds a run; its time varies little
                    r = {"task": name, "n": n, "k_t": k_t, "solver": s, **measure(s, problem, env, k)}
                    got.append(r)
                    log(f"{name} n={n} K_T={k_t:g} {s}: {r['wall_s']:.2f} s, f={r['objective']:.10g}, "
                        f"viol={r['max_violation']:.1e} ({r['note']})")
                best = min((r["objective"] for r in got if r["max_violation"] <= STRICT), default=np.nan)
                for r in got:
                    r["gap"] = r["objective"] / best - 1.0
                rows.extend(got)
    text = report(rows, skipped, sizes, kts, argv if argv is not None else sys.argv[1:])
    outputs.write_text(args.out, text)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    outputs.write_text(str(Path(args.out).with_suffix(".csv")), buf.getvalue())
    log(f"wrote {args.out}")
    return 0


def casadi_version() -> str:
    try:
        import casadi
    except ImportError:
        return "not installed"
    return casadi.__version__


def report(rows, skipped, sizes, kts, argv) -> str:
    out = ["# Scaling on dense paths", "",
           f"Made by `python benchmarks/scaling.py {' '.join(argv)}`.", "",
           *[f"- {k}: {v}" for k, v in machine().items() if k != "pyswarms"],
           f"- casadi: {casadi_version()}", f"- load average at the end (1 / 5 / 15 min): {load_average()}", "",
           "Wall time: build and solve, median of the repeats; f and the max violation re-judged exactly by "
           "`problem.evaluate` (every knot and every interior velocity peak); gap: f over the least f of the "
           "exactly feasible answers (max violation <= 1e-7) of the row, minus one.", ""]
    for s, m in sorted(skipped):
        out.append(f"- `{s}` skipped beyond n = {m} (its time grows as n^3 or its budget with n).")
    out += ["", "| task | n | K_T | solver | wall s | f | max violation | gap | note |",
            "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['task']} | {r['n']} | {r['k_t']:g} | {r['solver']} | {r['wall_s']:.3f} | "
                   f"{r['objective']:.10g} | {r['max_violation']:.1e} | {r['gap']:.1e} | {r['note']} |")
    ks = " / ".join(f"{k:g}" for k in kts)
    out += ["", "## Recommended against CasADi + IPOPT (wall time ratio in each cell)", "",
            f"| task | n | recommended s, K_T = {ks} | casadi s | ratio | worst ratio |", "|---|---|---|---|---|---|"]
    by = {}
    for r in rows:
        by.setdefault((r["task"], r["n"]), {}).setdefault(r["solver"], {})[r["k_t"]] = r["wall_s"]
    for (t, n), d in by.items():
        if "recommended" in d and "casadi" in d:
            common = [k for k in kts if k in d["recommended"] and k in d["casadi"]]
            ratios = [d["recommended"][k] / d["casadi"][k] for k in common]
            ours = " / ".join(f"{d['recommended'][k]:.2f}" for k in common)
            theirs = " / ".join(f"{d['casadi'][k]:.2f}" for k in common)
            each = " / ".join(f"{x:.2f}" for x in ratios)
            out.append(f"| {t} | {n} | {ours} | {theirs} | {each} | {max(ratios):.2f} |")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())
