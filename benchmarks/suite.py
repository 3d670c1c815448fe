"""The recommended solver over the problem suite, against the targets of issue 9, and multi-start SQP with
exact gradients against the finite-difference multi-start it replaced (same starts). Writes
reports/suite_benchmark.md (or --out), Markdown, task by task, with the command that made it.

    .venv/bin/python benchmarks/suite.py [--seeds 30] [--ms-starts 16] [--alcpso-seeds 3] [--only TASK[,TASK]]
                                         [--out FILE] [--skip-multistart] [--skip-recommended]

Targets (every suite task, K_T in {1, 0.5, 0}, seeds [seeds] default, default + 1, ...): every run
feasible (max violation <= 1e-4), median gap to the best-known <= 0.01 %, worst <= 0.1 %, median wall
time <= 0.5 s on the paper's task and <= 2 s on the 49-point circle. The best-known optima come from
data/problems/best_known.csv (benchmarks/best_known.py). Runs are one at a time (the wall times are the
solver's own ``wall_s``; the CPU column is the process time of the call, which other load on the machine
cannot take). Progress goes to stderr.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from dataclasses import replace
from datetime import UTC, datetime

import fd_baseline
import numpy as np
from common import log

from alcpso.base import outputs
from alcpso.solvers import solve
from alcpso.solvers.recommended import polish_count
from alcpso.solvers.result import FEASIBILITY_TOL, gap_percent
from alcpso.task import problems
from alcpso.task.problem import TimeJerkProblem

K_T = (1.0, 0.5, 0.0)
WALL_TARGET = {"paper": 0.5, "circle_49": 2.0}


def grid(names):
    """Every (task, K_T) of the benchmark: (name, env, k_t, problem, best-known f from data/problems)."""
    bk = problems.best_known_objectives()
    for name in names:
        env = problems.task(name)
        for k_t in K_T:
            yield name, env, k_t, TimeJerkProblem.from_environment(env, k_t=k_t), bk[(name, k_t)]


def recommended_rows(names, seeds):
    rows = []
    for name, env, k_t, p, ref in grid(names):
        runs = []
        for s in range(seeds):
            c0 = time.process_time()
            r = solve(p, "recommended", env, seed=env.seeds.default + s)
            runs.append((r, time.process_time() - c0))
        gaps = [gap_percent(r.objective, ref) for r, _ in runs]
        walls = [r.wall_s for r, _ in runs]
        cpus = [c for _, c in runs]
        feas = sum(r.feasible for r, _ in runs)
        row = dict(task=name, joints=p.joints, n=p.intervals, k_t=k_t, runs=len(runs), feasible=feas,
                   worst_violation=max(r.max_violation for r, _ in runs), best_known=ref,
                   best=min(r.objective for r, _ in runs), median_gap=statistics.median(gaps),
                   worst_gap=max(gaps), median_wall=statistics.median(walls), max_wall=max(walls),
                   median_cpu=statistics.median(cpus),
                   path=("IPOPT" if all("large-scale path" in r.message for r, _ in runs)
                         else f"SLSQP x{1 + polish_count(env.recommended, p.intervals)}"))
        limit = WALL_TARGET.get(name)
        row["ok"] = (feas == len(runs) and row["median_gap"] <= 0.01 and row["worst_gap"] <= 0.1
                     and (limit is None or row["median_wall"] <= limit))
        rows.append(row)
        log(f"{name} K_T={k_t:g}: {feas}/{len(runs)} feasible, median gap {row['median_gap']:+.5f} %, "
            f"worst {row['worst_gap']:+.5f} %, median wall {row['median_wall']:.3f} s")
    return rows


def alcpso_rows(names, seeds):
    """The paper's ALCPSO with its own settings on the same tasks, for comparison (few seeds: it is slow)."""
    rows = []
    for name, env, k_t, p, ref in grid(names):
        runs = [solve(p, "alcpso", env, seed=env.seeds.default + s) for s in range(seeds)]
        gaps = [gap_percent(r.objective, ref) for r in runs]
        rows.append(dict(task=name, k_t=k_t, runs=seeds, feasible=sum(r.feasible for r in runs),
                         median_gap=statistics.median(gaps), worst_gap=max(gaps),
                         median_wall=statistics.median(r.wall_s for r in runs)))
        log(f"alcpso {name} K_T={k_t:g}: median gap {rows[-1]['median_gap']:+.3f} %")
    return rows


def exact_multistart(problem, settings, seed):
    """``sqp.multistart`` now, per start: (f if feasible else inf, SLSQP iterations), same starts as
    ``fd_baseline.multistart``; all starts in lockstep, one batched evaluation per step."""
    from alcpso.solvers.slsqp import one_blas_thread
    from alcpso.solvers.sqp import run_starts

    with one_blas_thread():
        runs = run_starts(problem, settings, fd_baseline.starts_of(problem, settings, seed))
    e = problem.evaluate(np.array([r.x for r in runs]))
    return [(float(f) if v <= FEASIBILITY_TOL else np.inf, r.nit)
            for r, f, v in zip(runs, e.objective, e.max_violation)]


def multistart_rows(names, starts, seed):
    """Both multi-starts over the same starts: the one before exact gradients, and ``sqp.multistart``."""
    rows = []
    for name, env, k_t, p, _ in grid(names):
        settings = replace(env.sqp, starts=starts)
        out = {}
        for label, run, st in (("fd", fd_baseline.multistart, settings),
                               ("exact", exact_multistart, replace(settings, gradient="exact"))):
            t0 = time.perf_counter()
            runs = run(p, st, seed)
            out[label] = (time.perf_counter() - t0, runs)
        best = min(f for _, runs in out.values() for f, _ in runs)
        row = dict(task=name, n=p.intervals, k_t=k_t, starts=starts)
        for label, (wall, runs) in out.items():
            fs = np.array([f for f, _ in runs])
            row[f"f_{label}"] = float(fs.min())
            row[f"wall_{label}"] = wall
            row[f"nit_{label}"] = sum(it for _, it in runs)
            row[f"hits_{label}"] = int(np.sum(fs <= best * (1 + 1e-6)))
        rows.append(row)
        log(f"multistart {name} K_T={k_t:g}: fd {row['wall_fd']:.2f} s f={row['f_fd']:.6f} ({row['hits_fd']} at best), "
            f"exact {row['wall_exact']:.2f} s f={row['f_exact']:.6f} ({row['hits_exact']} at best)")
    return rows


def render(rec, ms, al, args, started, elapsed) -> str:
    cmd = "python benchmarks/suite.py " + " ".join(args)
    load = " / ".join(f"{v:.1f}" for v in os.getloadavg())
    out = ["# The problem suite: the recommended solver against the targets, exact against finite-difference gradients",
           "",
           f"Command: `{cmd.strip()}` ({started}, {elapsed:.0f} s; {os.cpu_count()} CPUs, load average "
           f"{load} at the end: wall times on a shared machine are longer than CPU times).", ""]
    if rec:
        out += ["## Recommended solver (`alcpso solve` without `--method`)", "",
                "Gap = (f - best-known) / best-known, best-known from `data/problems/best_known.csv`; a negative "
                "gap is a point better than the best-known. path: IPOPT (the large-scale path) or SLSQP x k, k runs "
                "(the uniform start plus the pool's points). "
                "Targets: all feasible, median gap <= 0.01 %, worst <= 0.1 %, median wall <= 0.5 s (paper) and "
                "<= 2 s (circle_49).", "",
                "| task | joints | n | K_T | path | feasible | worst violation | best-known f | median gap % | "
                "worst gap % | median wall s | max wall s | median CPU s | targets |",
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in rec:
            out.append(f"| {r['task']} | {r['joints']} | {r['n']} | {r['k_t']:g} | {r['path']} "
                       f"| {r['feasible']}/{r['runs']} | {r['worst_violation']:.1e} | {r['best_known']:.6f} "
                       f"| {r['median_gap']:+.5f} | {r['worst_gap']:+.5f} | {r['median_wall']:.3f} "
                       f"| {r['max_wall']:.3f} | {r['median_cpu']:.3f} | {'met' if r['ok'] else 'NOT met'} |")
        met = sum(r["ok"] for r in rec)
        out += ["", f"Targets met on {met} of {len(rec)} task/weighting rows.", ""]
    if al:
        out += ["## For comparison: ALCPSO with the paper's settings (`--method alcpso`)", "",
                "| task | K_T | runs | feasible | median gap % | worst gap % | median wall s |",
                "|---|---|---|---|---|---|---|"]
        for r in al:
            out.append(f"| {r['task']} | {r['k_t']:g} | {r['runs']} | {r['feasible']}/{r['runs']} "
                       f"| {r['median_gap']:+.3f} | {r['worst_gap']:+.3f} | {r['median_wall']:.2f} |")
        out.append("")
    if ms:
        out += ["## Multi-start SQP: exact gradients against finite differences, same starts", "",
                "fd = the SLSQP run of the multi-start before exact gradients (`benchmarks/fd_baseline.py`: central "
                "differences, both signs as separate constraints, f unscaled, one start after the other); "
                "exact = `alcpso.solvers.sqp.multistart` now (exact Jacobians, one constraint 1 - x^2 per piece, "
                "f scaled by its value at the uniform start, every start's SLSQP in lockstep with one batched "
                "evaluation per step: `alcpso.solvers.slsqp`). Same seed, same starts (the uniform start and "
                "uniform points on the simplex). "
                "at best = starts whose run ends feasible within 1e-6 of the best f of both; "
                "ms/it = wall time per SLSQP iteration.", "",
                "| task | n | K_T | starts | fd f | fd wall s | fd at best | fd ms/it | exact f | exact wall s "
                "| exact at best | exact ms/it | speed-up (wall) | speed-up (per iteration) |",
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in ms:
            it_fd = 1e3 * r["wall_fd"] / max(r["nit_fd"], 1)
            it_ex = 1e3 * r["wall_exact"] / max(r["nit_exact"], 1)
            out.append(f"| {r['task']} | {r['n']} | {r['k_t']:g} | {r['starts']} | {r['f_fd']:.6f} "
                       f"| {r['wall_fd']:.2f} | {r['hits_fd']} | {it_fd:.2f} | {r['f_exact']:.6f} "
                       f"| {r['wall_exact']:.2f} | {r['hits_exact']} | {it_ex:.2f} "
                       f"| {r['wall_fd'] / r['wall_exact']:.1f}x | {it_fd / it_ex:.1f}x |")
        total_fd = sum(r["wall_fd"] for r in ms)
        total_ex = sum(r["wall_exact"] for r in ms)
        out += ["", f"All rows: {total_fd:.1f} s with finite differences, {total_ex:.1f} s exact "
                    f"({total_fd / total_ex:.1f}x).", ""]
    return "\n".join(out)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--ms-starts", type=int, default=16)
    ap.add_argument("--only", default=None)
    ap.add_argument("--out", default="reports/suite_benchmark.md")
    ap.add_argument("--skip-multistart", action="store_true")
    ap.add_argument("--alcpso-seeds", type=int, default=3, help="ALCPSO runs per task and K_T (0: none)")
    ap.add_argument("--skip-recommended", action="store_true")
    args = ap.parse_args(argv)
    names = [p.stem for p in problems.suite()] if args.only is None else args.only.split(",")
    started = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    t0 = time.perf_counter()
    rec = [] if args.skip_recommended else recommended_rows(names, args.seeds)
    al = alcpso_rows(names, args.alcpso_seeds) if args.alcpso_seeds > 0 else []
    ms = [] if args.skip_multistart else multistart_rows(names, args.ms_starts, seed=2017)
    text = render(rec, ms, al, argv, started, time.perf_counter() - t0)
    outputs.write_text(args.out, text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
