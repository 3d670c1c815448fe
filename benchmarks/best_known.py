"""The best-known optimum of every suite task at K_T in {1, 0.5, 0}: a thorough multi-start SQP with exact
gradients, written to data/problems/best_known.csv (benchmarks and tests read it, never recompute it).

    .venv/bin/python benchmarks/best_known.py [--starts 48] [--seed 2017] [--only TASK[,TASK]]

Per task and weighting: SLSQP from the uniform start, from ``starts - 1`` points uniform on the simplex
{h >= lo, sum h <= T_m} (as ``multistart``) and from ``starts`` strictly feasible points (a simplex
direction scaled into its feasible segment, ``space.FeasibleSampler``), every constraint given to SLSQP
(no screening); the best point whose max violation is <= 1e-7 (rounding) is kept. With ``--only`` the other rows
of an existing file are kept. Progress goes to stderr.

The dense tasks (``problems.DENSE``, hundreds of intervals; dense SLSQP would take hours) are certified
with ``--dense`` by IPOPT on the sparse formulation (``alcpso.solvers.largescale``, every limit exact)
from several starts: the plan-shaped start at 0.6, 0.8 and 0.95 T_m and the uniform start; the best
point whose exact max violation (``problem.evaluate``) is <= 1e-7 is kept, the other rows are kept.
A row is replaced only by a lower f, or when the task changed under it (its h no longer evaluates to its f).

    .venv/bin/python benchmarks/best_known.py --dense [--only circle_193]
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
import time
from dataclasses import replace

import numpy as np
from common import log

from alcpso.base import outputs, resources
from alcpso.base.errors import InputError
from alcpso.solvers.result import STRICT
from alcpso.solvers.slsqp import one_blas_thread
from alcpso.solvers.space import FeasibleSampler, uniform_on_simplex
from alcpso.solvers.sqp import run_starts
from alcpso.task import problems
from alcpso.task.problem import TimeJerkProblem

K_T = (1.0, 0.5, 0.0)
# A best-known point must satisfy the constraints to rounding, not only to the feasibility tolerance
# 1e-4 (which an unconverged SLSQP run can use to undercut the optimum: circle_13, K_T = 1, by 2e-6).
FIELDS = ["task", "k_t", "objective", "total_time", "jerk_integral", "max_violation", "starts", "h"]


def certify(name: str, k_t: float, starts: int, seed: int) -> dict:
    """The best strictly feasible point of a thorough multi-start SLSQP on one (task, K_T): its CSV row."""
    env = problems.task(name)
    p = TimeJerkProblem.from_environment(env, k_t=k_t)
    settings = replace(env.sqp, gradient="exact", screen=0.0, starts=starts)
    rng = np.random.default_rng(seed)                   # the starts of sqp.multistart for this seed
    X = np.vstack([p.uniform_start(), uniform_on_simplex(rng, starts - 1, p.intervals, p.limits.total_time_s),
                   FeasibleSampler(p, settings.lo_fraction)(np.random.default_rng(seed + 1), starts)])
    with one_blas_thread():
        xs = np.array([r.x for r in run_starts(p, settings, X)])
    e = p.evaluate(xs)
    key = np.where(e.max_violation <= STRICT, e.objective, np.inf)
    best = xs[int(np.argmin(key))]
    e = p.evaluate(best)
    return {"task": name, "k_t": k_t, "objective": f"{e.objective[0]:.10g}", "total_time": f"{e.total_time[0]:.10g}",
            "jerk_integral": f"{e.jerk_integral[0]:.10g}", "max_violation": f"{e.max_violation[0]:.3g}",
            "starts": 2 * starts, "h": json.dumps([float(f"{v:.12g}") for v in best])}


def certify_dense(name: str, k_t: float) -> dict:
    """The best strictly feasible IPOPT answer from several starts on one dense (task, K_T): its CSV row."""
    from alcpso.solvers import largescale

    p = TimeJerkProblem.from_environment(problems.task(name), k_t=k_t)
    starts = [largescale.start_h(p, fill) for fill in (0.6, 0.8, 0.95)] + [p.uniform_start()]
    answers = [largescale.run(p, h0=h0) for h0 in starts]
    for a in answers:
        log(f"  {name} K_T={k_t:g}: f = {a.objective:.10g}, max violation {a.max_violation:.1e}, "
            f"{a.iterations} it, {a.build_s + a.solve_s:.1f} s")
    best = min((a for a in answers if a.max_violation <= STRICT), key=lambda a: a.objective)
    e = p.evaluate(best.h[None])
    return {"task": name, "k_t": k_t, "objective": f"{e.objective[0]:.10g}", "total_time": f"{e.total_time[0]:.10g}",
            "jerk_integral": f"{e.jerk_integral[0]:.10g}", "max_violation": f"{e.max_violation[0]:.3g}",
            "starts": len(starts), "h": json.dumps([float(f"{v:.12g}") for v in best.h])}


def still_holds(name: str, k_t: float, row: dict) -> bool:
    """Whether an earlier row is still the task's: its h evaluates to its f (a changed task, its alpha or its
    limits, makes the row void, and a void row is replaced whatever its f)."""
    p = TimeJerkProblem.from_environment(problems.task(name), k_t=k_t)
    try:
        f = float(p.evaluate(np.array(json.loads(row["h"]))[None]).objective[0])
    except InputError:
        return False
    return abs(f - float(row["objective"])) <= 1e-8 * max(1.0, abs(f))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=48)
    ap.add_argument("--seed", type=int, default=2017)
    ap.add_argument("--only", default=None)
    ap.add_argument("--dense", action="store_true", help="certify the dense tasks (IPOPT) instead")
    args = ap.parse_args(argv)
    target = resources.data("problems", "best_known.csv")
    names = [p.stem for p in problems.suite(dense=True)]
    own = list(problems.DENSE) if args.dense else [n for n in names if n not in problems.DENSE]
    only = own if args.only is None else args.only.split(",")
    rows = {}
    if target.exists():                            # the rows not made now are kept
        rows = {(r["task"], float(r["k_t"])): r for r in problems.read_best_known_rows()}
    for name in only:
        for k_t in K_T:
            t0 = time.perf_counter()
            dense = name in problems.DENSE
            row = certify_dense(name, k_t) if dense else certify(name, k_t, args.starts, args.seed)
            old = rows.get((name, k_t))
            if old is None or not still_holds(name, k_t, old) or float(row["objective"]) <= float(old["objective"]):
                rows[(name, k_t)] = row
            else:                                  # a best-known is never replaced by a worse one
                log(f"  kept the earlier f = {old['objective']} (now {row['objective']})")
            log(f"{name} K_T={k_t:g}: f = {rows[(name, k_t)]['objective']} ({time.perf_counter() - t0:.1f} s)")
    out = io.StringIO()
    # One line true of every row, whichever run made it: a row's own `starts` says how hard it was searched.
    out.write(f"# made by: .venv/bin/python benchmarks/best_known.py --seed {args.seed} [--starts S] [--only TASKS] "
              "(starts = 2 S SLSQP runs); the dense tasks by: .venv/bin/python benchmarks/best_known.py --dense "
              "(starts = IPOPT starts)\n")
    w = csv.DictWriter(out, fieldnames=FIELDS, lineterminator="\n")
    w.writeheader()
    for name in names:
        for k_t in K_T:
            if (name, k_t) in rows:
                w.writerow({k: rows[(name, k_t)][k] for k in FIELDS})
    outputs.write_text(target, out.getvalue())
    return 0


if __name__ == "__main__":
    sys.exit(main())
