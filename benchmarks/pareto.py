"""The time-jerk Pareto front: wall time of the 41 + 41 points, and its quality against NSGA-II (pymoo).

    .venv/bin/python benchmarks/pareto.py [--problem paper|other|both] [--points 41] [--jobs 2]
                                          [--factors 1,10] [--best-points 161] [--out reports/pareto.md]

Per task: (1) the front (weighted sums and epsilon-constraints, ``--points`` each) on a warm pool of
``--jobs`` processes, timed from the anchors to the last point (the pool's start is timed apart: a
notebook or the CLI pays it once); (2) NSGA-II at ``--factors`` times our evaluations, seeded; (3)
pymoo's hypervolume and IGD of every front against the best-known front, the non-dominated union of
all of them and a denser epsilon front of ``--best-points`` points; (4) every front point sampled at
200 Hz against every limit. The targets (issue 11): the wall time of the paper's 41 + 41 points <= 10 s
on this 2-core machine, every point feasible (max violation <= 1e-4), our hypervolume at least NSGA-II's
at the same evaluations and within 0.1 % of the best-known front's. Progress goes to stderr.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import sys
import time

import numpy as np
from common import load_average, log, machine, table

from alcpso import TimeJerkProblem, pareto, study
from alcpso.base import resources
from alcpso.base.outputs import write_text
from alcpso.pareto import compare
from alcpso.task import environment

TARGET_WALL_S = 10.0


def _warm(_):
    """Import what a point needs, in a worker (the pool's start-up, timed apart)."""
    import scipy.optimize  # noqa: F401

    import alcpso.solvers.sqp  # noqa: F401

    return True


def sampled_excess(env, df) -> float:
    """Largest excess over any limit of any front point, sampled at 200 Hz (the evaluator not asked)."""
    p = TimeJerkProblem.from_environment(env, k_t=0.0)
    lim = env.limits
    worst = 0.0
    for r in pareto.nondominated(df).itertuples():
        _, s = p.trajectory(np.array(r.h)).sample(200.0)
        for key, b in (("velocity", lim.velocity_deg_s), ("acceleration", lim.acceleration_deg_s2),
                       ("jerk", lim.jerk_deg_s3)):
            worst = max(worst, float((np.abs(s[key]).max(axis=0) - np.array(b)).max()))
        worst = max(worst, sum(r.h) - r.tau)
    return worst


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", choices=("paper", "other", "both"), default="both")
    ap.add_argument("--points", type=int, default=41)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--factors", default="1,10", help="NSGA-II evaluations as multiples of ours")
    ap.add_argument("--best-points", type=int, default=161)
    ap.add_argument("--pop-size", type=int, default=100)
    ap.add_argument("--out", default="reports/pareto.md")
    a = ap.parse_args(argv)
    factors = [int(f) for f in a.factors.split(",") if f]
    tasks = {}
    if a.problem in ("paper", "both"):
        tasks["paper"] = environment.load()
    if a.problem in ("other", "both"):
        tasks["five_joint"] = environment.load(resources.data("problems", "five_joint.toml"))
    load_before = load_average()
    timing_rows, quality_md, checks = [], [], []
    t_pool = time.perf_counter()
    with study.processes(a.jobs) as pmap:
        list(pmap(_warm, range(max(a.jobs, 1))))
        pool_s = time.perf_counter() - t_pool
        log(f"pool of {a.jobs} started in {pool_s:.1f} s")
        for name, env in tasks.items():
            t0 = time.perf_counter()
            df = pareto.front(env, a.points, "sqp", pmap, progress=log)
            wall = time.perf_counter() - t0
            front = pareto.nondominated(df)
            timing_rows.append([name, f"{a.points} + {a.points}", f"{wall:.2f} s", f"{df['wall_s'].sum():.2f} s",
                                int(df["nfev"].sum()) + df.attrs["anchor_nfev"], len(front),
                                f"{int(df['feasible'].sum())}/{len(df)}", f"{df['max_violation'].max():.2g}",
                                f"{sampled_excess(env, df):.2g}"])
            log(f"{name}: {a.points} + {a.points} points in {wall:.2f} s")
        t0 = time.perf_counter()
        results = compare(tasks, a.points, "sqp", factors, a.best_points, pmap, pop_size=a.pop_size,
                          progress=log)
        log(f"comparison in {time.perf_counter() - t0:.1f} s")
    for name, r in results.items():
        q = r["quality"].copy()
        rows = [[idx, int(row["points"]), int(row["evaluations"]), f"{row['hypervolume']:.6f}",
                 f"{row['hv % of best-known']:.3f}", f"{row['hv % of best-known, same size']:.3f}",
                 f"{row['IGD']:.5f}"] for idx, row in q.iterrows()]
        best_t, best_j = r["best_known"]
        quality_md.append(f"### {name}\n\nbest-known front: {len(best_t)} points (ours, NSGA-II"
                          + (f", a {a.best_points}-point epsilon front" if a.best_points else "") + ")\n\n"
                          + table(["front", "points", "evaluations", "hypervolume", "% of best-known",
                                 "% of the best as many best-known points", "IGD"], rows))
        ours = q.loc["ours"]
        if "NSGA-II 1x" in q.index:
            at_least = ours["hypervolume"] >= q.at["NSGA-II 1x", "hypervolume"]
            checks.append(f"- {name}: our hypervolume {'>=' if at_least else '<'} "
                          f"NSGA-II's at the same evaluations ({ours['hypervolume']:.6f} vs "
                          f"{q.at['NSGA-II 1x', 'hypervolume']:.6f})")
        below, same = 100 - ours["hv % of best-known"], 100 - ours["hv % of best-known, same size"]
        checks.append(f"- {name}: our hypervolume is {below:.3f} % below the best-known front's (target <= 0.1 %: "
                      f"{'met' if below <= 0.1 else 'NOT met'}); {same:.3f} % below the best {int(ours['points'])} "
                      f"points of the best-known front (no front of {int(ours['points'])} points chosen from it "
                      f"comes closer than {100 - (100 - below) / (100 - same) * 100:.3f} % to the whole)")
    paper_row = next((r for r in timing_rows if r[0] == "paper"), None)
    if paper_row is not None:
        wall = float(paper_row[2].split()[0])
        checks.insert(0, f"- paper: {paper_row[1]} points in {wall:.2f} s wall (target <= {TARGET_WALL_S:g} s: "
                         f"{'met' if wall <= TARGET_WALL_S else 'NOT met'}; load average before the run {load_before})")
    m = machine()
    command = " ".join([".venv/bin/python", "benchmarks/pareto.py", *(argv if argv is not None else sys.argv[1:])])
    text = "\n".join([
        "# Pareto fronts: timing and quality (benchmarks/pareto.py)", "",
        f"- date: {_dt.datetime.now(_dt.UTC):%Y-%m-%d %H:%M} UTC",
        f"- command: `{command}`",
        f"- machine: {m['cpu']}; load average before / after: {load_before} / {load_average()}",
        f"- {a.jobs} worker processes (pool start-up {pool_s:.1f} s, not in the front's wall time)", "",
        "## Targets", "", *checks, "",
        "## The front: wall time and feasibility", "",
        "Wall: from the anchors to the last point, on the warm pool. Point CPU: the points' own solver times "
        "added up. Violation: the evaluator's; sampled: the largest excess over a limit, the trajectory "
        "sampled at 200 Hz (negative: inside).", "",
        table(["task", "points", "wall", "point CPU", "evaluations", "non-dominated", "feasible", "max violation",
               "sampled excess"], timing_rows), "",
        "## Quality: pymoo's hypervolume and IGD", "",
        "In the plane (total time, log10 jerk integral), each mapped to [0, 1] by the best-known front's "
        "range; reference point (1.1, 1.1). NSGA-II: pymoo's NSGA2 as shipped, population "
        f"{a.pop_size}, first population uniform on the simplex Σh <= T_m, seed [seeds] default.", "",
        "\n\n".join(quality_md), "",
    ])
    write_text(a.out, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
