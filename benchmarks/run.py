"""Speed and quality benchmarks of alcpso, measured side by side in one run; writes reports/benchmarks.md.

    .venv/bin/python benchmarks/run.py --out reports/benchmarks.md      # what `make bench` runs
    .venv/bin/python benchmarks/run.py --quick --out /tmp/bench.md      # smoke run, fewer seeds

Sections: (1) the paper's Table 2 re-run and timed against the paper's MATLAB times; (2) ALCPSO
against pyswarms, scipy's differential_evolution and multi-start SLSQP on the same evaluation budget;
(3) problem.evaluate throughput against a per-particle loop with scipy's CubicSpline. Where a goal
is missed the report shows by how much and a cProfile of the culprit. Progress goes to stderr.
Run it as a script (its sibling modules are imported by name).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import math
import os
import shlex
import statistics
import subprocess
import sys
import time
from pathlib import Path

import peers
import table2
import throughput
from common import fmt_g, fmt_s, load_average, log, machine, set_blas_threads, table

from alcpso.base.outputs import write_text
from alcpso.solvers.result import gap_percent
from alcpso.task.environment import load
from alcpso.task.problem import TimeJerkProblem

ROOT = Path(__file__).resolve().parent.parent
GOAL_RATE = 1_000_000          # particle-evaluations per second at P = 400


def _git() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + (" with uncommitted changes to tracked files" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _spread(xs, fmt) -> str:
    """median [min, max] of the finite values."""
    xs = [x for x in xs if x == x and not math.isinf(x)]
    if not xs:
        return "–"
    if len(xs) == 1:
        return fmt(xs[0])
    return f"{fmt(statistics.median(xs))} [{fmt(min(xs))}, {fmt(max(xs))}]"


def _pct(x: float) -> str:
    return "–" if x != x else f"{x:+.3f}%"


# ---------------------------------------------------------------------------------------------
# report sections


def section_machine(info: dict, load_start: str, load_end: str, blas_threads: int, probe) -> str:
    if probe:
        (n1, t1, h1), (n2, t2, h2) = probe[0], probe[1]
        probe_text = (f"Measured in this run (multi-start SLSQP, 4 starts, K_T = 1, best of 2): {fmt_s(t1)} with "
                      f"{n1} thread, {fmt_s(t2)} with {n2} ({t2 / t1:.1f}×), and the answers "
                      + ("are bit-for-bit the same." if h1 == h2 else "differ in their last bits (the same seed "
                         "gives a different h with a different BLAS thread count)."))
    else:
        probe_text = "(Not measured in this run.)"
    return "\n".join([
        "## Machine",
        "",
        f"- CPU: {info['cpu']}; {info['os']}",
        f"- Python {info['python']}; numpy {info['numpy']}; scipy {info['scipy']}; pyswarms {info['pyswarms']}",
        f"- BLAS threads: {info['blas_threads']} "
        + (f"(set by `--blas-threads {blas_threads}`" if blas_threads > 0 else "(the libraries' own default")
        + f"; thread variables: {info['thread_env']}). The swarm solvers' hot path (`problem.evaluate`) is "
        "element-wise NumPy on small arrays and makes no BLAS call, so it runs on one core whatever this "
        "setting. SLSQP's dense subproblem (about 180 constraints by 8 variables) does call BLAS. "
        + probe_text + " The benchmark therefore pins the thread count (default 1).",
        f"- Load average (1 / 5 / 15 min): {load_start} at the start, {load_end} at the end (this run "
        f"counts 1). On this {os.cpu_count()}-core machine a load above {os.cpu_count()} means runnable "
        "processes waited for a CPU, and other work shares caches and memory bandwidth below that; timings are "
        "best-of-k (section 3) or best of repeated identical runs (section 1) to reduce that effect, and "
        "process CPU time is shown beside wall time; a busy neighbour still inflates even CPU time a little "
        "(shared cache and memory bandwidth; steal time in this VM). The peer comparison (section 2) "
        "reports every run's own wall time.",
    ])


def section_table2(rows, refs: dict, repeats: int, seed: int) -> tuple[str, float, float]:
    paper, paper_note = table2.paper_table()
    paper_total = sum(v[3] for v in paper.values())
    out = ["## 1. The paper's Table 2: ALCPSO, paper settings, one seed", "",
           f"ALCPSO with the paper's settings (`[alcpso]` of environment.toml: 40 particles, k_max = 100, "
           f"nu_max = 100, r0 = 1000, eps = eps_g = 1e-4), seed {seed}; each weighting run "
           + (f"{repeats} times with the same seed (identical results, checked bit for bit) and timed by the "
              "solver's own `wall_s`; the table shows the best, and the process CPU time of that call (the "
              "solvers are single-threaded: on a shared machine CPU time is the closer guess of an idle "
              "machine's wall time)."
              if repeats > 1 else "once, timed by the solver's own `wall_s` and the process CPU time of the call.")
           + " Paper times are MATLAB's on an "
           "unstated 2017 machine, so the ratio is a plain comparison of the two runs, not of the languages.",
           ""]
    head = ["K_T", "paper f", "our f", "ours vs paper", "best-known f", "ours vs best-known", "paper Σh",
            "our Σh", "max violation", "evaluations", "generations", "paper time", "our time", "our CPU time",
            "paper / ours"]
    body = []
    total = 0.0
    for r in rows:
        pf, psum, _, pt = paper.get(r.k_t, (math.nan,) * 4)
        ref = refs.get(r.k_t)
        total += r.wall_best
        body.append([f"{r.k_t:g}", fmt_g(pf), f"{r.objective:.6g}" + ("" if r.feasible else " (infeasible)"),
                     _pct(gap_percent(r.objective, pf)),
                     fmt_g(ref.objective, 8) if ref else "–",
                     _pct(gap_percent(r.objective, ref.objective)) if ref else "–",
                     fmt_g(psum), f"{r.total_time:.4f}", f"{r.max_violation:.2g}", r.nfev, r.generations,
                     f"{pt:g} s", fmt_s(r.wall_best), fmt_s(r.cpu_best), f"{pt / r.wall_best:,.0f}×"])
    cpu = sum(r.cpu_best for r in rows)
    body.append(["**total**", "", "", "", "", "", "", "", "", sum(r.nfev for r in rows), "",
                 f"**{paper_total:.1f} s**", f"**{fmt_s(total)}**", f"**{fmt_s(cpu)}**",
                 f"**{paper_total / total:,.0f}×**"])
    out.append(table(head, body))
    out.append("")
    worse = [r for r in rows if not r.feasible or r.objective > paper.get(r.k_t, (math.inf,))[0]]
    out.append(f"Every weighting feasible and at or below the paper's objective: "
               f"{'yes' if not worse else 'no: K_T = ' + ', '.join(f'{r.k_t:g}' for r in worse)}. "
               "Best-known: multi-start SLSQP with the environment's start count (section 2 says how). "
               "Paper values from `alcpso.task.paper.table(2)` (data/paper/table2.csv)"
               + (f"; **{paper_note}**." if paper_note else ", the same as the printed table."))
    ok = total < table2.GOAL_TOTAL_S
    out.append("")
    out.append(f"**Goal: the whole Table 2 in under {table2.GOAL_TOTAL_S:g} s of solver time — "
               + (f"met: {fmt_s(total)}, {table2.GOAL_TOTAL_S / total:.1f}× inside the goal.**" if ok else
                  f"missed: {fmt_s(total)}, {total / table2.GOAL_TOTAL_S:.2f}× the goal "
                  f"({fmt_s(total - table2.GOAL_TOTAL_S)} over; CPU time {fmt_s(cpu)}); profile below.**"))
    return "\n".join(out), total, cpu


def section_peers(runs, refs: dict, k_ts, seeds, sensitivity) -> str:
    out = ["## 2. ALCPSO against the peers a user would pick instead", "",
           f"Same problem, same box, same evaluation budget: each peer gets ALCPSO's own evaluation count for "
           f"that weighting and seed. Seeds {', '.join(map(str, seeds))}; cells are median [min, max] over the "
           f"seeds; 'vs best-known' is (f - f*) / f* with f* the best-known objective (multi-start SLSQP, "
           f"{'; '.join(f'K_T = {k:g}: f* = {refs[k].objective:.8g}' for k in k_ts)}). A run is feasible "
           "when its max violation is at most 1e-4 in the constraint's own units; the objective is "
           "re-evaluated by `problem.evaluate` for every method alike.", ""]
    methods = list(dict.fromkeys(r.method for r in runs))
    head = ["method", "feasible", "objective", "vs best-known", "max violation", "wall time", "evaluations",
            "wall vs ALCPSO"]
    for k_t in k_ts:
        out += [f"### K_T = {k_t:g}", ""]
        alc = {r.seed: r for r in runs if r.k_t == k_t and r.method == methods[0]}
        body = []
        for m in methods:
            rs = [r for r in runs if r.k_t == k_t and r.method == m]
            errs = [r for r in rs if r.error]
            good = [r for r in rs if not r.error]
            if not good:
                body.append([m, f"error: {errs[0].error}" if errs else "–"] + ["–"] * (len(head) - 2))
                continue
            feas = sum(r.feasible for r in good)
            ref = refs[k_t].objective
            ratio = [r.wall_s / alc[r.seed].wall_s for r in good if r.seed in alc and alc[r.seed].wall_s > 0]
            body.append([m + (f" ({len(errs)} errors)" if errs else ""), f"{feas}/{len(good)}",
                         _spread([r.objective for r in good], lambda x: f"{x:.6g}"),
                         _spread([gap_percent(r.objective, ref) for r in good if r.feasible], _pct),
                         _spread([r.max_violation for r in good], lambda x: f"{x:.2g}"),
                         _spread([r.wall_s for r in good], fmt_s),
                         _spread([float(r.nfev) for r in good], lambda x: f"{x:.0f}"),
                         _spread(ratio, lambda x: f"{x:.2f}×")])
        out += [table(head, body), ""]
        stats = {}
        for m in methods:
            rs = [r for r in runs if r.k_t == k_t and r.method == m and not r.error]
            if rs and all(r.feasible for r in rs):
                stats[m] = (statistics.median(r.objective for r in rs), statistics.median(r.wall_s for r in rs))
        if stats:
            best_f = min(stats, key=lambda m: stats[m][0])
            fastest = min(stats, key=lambda m: stats[m][1])
            out += [f"Reading, among the methods feasible on every seed: lowest median objective "
                    f"{best_f} ({stats[best_f][0]:.8g}); shortest median wall time {fastest} "
                    f"({fmt_s(stats[fastest][1])}).", ""]
    out += ["Settings of the peers (chosen before the runs, the same for every weighting; details in "
            "`benchmarks/peers.py`):", "",
            f"- **pyswarms** `GlobalBestPSO`: 40 particles, w = {peers.PSO_OPTIONS['w']}, c1 = c2 = "
            f"{peers.PSO_OPTIONS['c1']} (Clerc's constriction as an inertia weight: the same dynamics as our "
            "CPSO), |v| ≤ box width, out-of-box positions set on the nearest edge, pyswarms' own uniform "
            f"initial positions; budget // 40 iterations. Constraints by a static exact penalty "
            f"f + {peers.PENALTY:g} · Σ_j max(0, g_j), far above the largest Lagrange multiplier ALCPSO reaches "
            "here (about 30). pyswarms draws from NumPy's global random state only; every run is preceded "
            "by `np.random.seed(seed)`, which makes it reproducible.",
            "- **scipy** `differential_evolution`: popsize 5 (40 members), `vectorized=True`, "
            "`updating='deferred'`, constraints as one `NonlinearConstraint(g, -inf, 0)`, `rng=default_rng(seed)`, "
            "`tol=0` (spend the whole budget), `polish=False` (polishing would exceed it), stopped by its "
            "callback when the next generation would not fit. Points are memoised, so scipy's repeated "
            "requests (constraints, then objective; the whole population again while none is feasible) "
            "cost one evaluation each; the memo's bookkeeping is charged to DE's wall time (about a tenth "
            "of it in our cProfile).",
            "- **multi-start SLSQP**: our `sqp` (SLSQP on the unrolled smooth constraints, batched "
            "finite-difference gradients) from the starts `multistart` uses, in its order (the uniform start, "
            "then uniform on the simplex from `default_rng(seed)`), for as long as the next start fits in the "
            "budget; best feasible wins. Its evaluations count every spline solve, finite-difference points "
            "included. The best-known reference is the same method with the environment's "
            f"{refs[k_ts[0]].note} and the default seed.",
            ""]
    if sensitivity:
        ps = [r.objective for r in runs if r.k_t == sensitivity[0].k_t and r.method == sensitivity[0].method
              and not r.error]
        out += [f"pyswarms' penalty weight, checked at K_T = {sensitivity[0].k_t:g}, seed {sensitivity[0].seed}, "
                f"same budget ({sensitivity[0].budget} evaluations), one seed only; for scale, pyswarms' "
                f"objective over the seeds above spans {min(ps):.6g} to {max(ps):.6g} with the chosen "
                f"{peers.PENALTY:g}." if ps else "", "",
                table(["penalty", "objective", "max violation", "feasible"],
                      [[r.note.replace("penalty ", ""), f"{r.objective:.6g}", f"{r.max_violation:.2g}",
                        "yes" if r.feasible else "no"] for r in sensitivity]), ""]
    out += ["<details><summary>Every run</summary>", "",
            table(["K_T", "seed", "method", "objective", "max violation", "feasible", "wall", "evaluations",
                   "budget", "note"],
                  [[f"{r.k_t:g}", r.seed, r.method, fmt_g(r.objective, 8), fmt_g(r.max_violation, 2),
                    "yes" if r.feasible else "no", fmt_s(r.wall_s), r.nfev, r.budget, r.error or r.note]
                   for r in runs]), "", "</details>"]
    return "\n".join(out)


def section_throughput(problem: TimeJerkProblem, thr, stages) -> tuple[str, float, float]:
    out = ["## 3. `problem.evaluate` throughput", "",
           "Particle-evaluations per second (objective and all 10 constraints per particle), timed with "
           f"`time.perf_counter`: for `evaluate`, best of {thr['k']} repeats per size, going round the sizes "
           f"{thr['rounds']} times (best over the rounds; the median column is the median repeat); for the "
           "loops, best of a few repeats. Each repeat lasts ≥ 20–50 ms so the timer's resolution does not "
           "matter. The CPU-time column is the rate by process CPU time (what other load cannot take away). "
           "Swarms are uniform on the simplex Σh ≤ T_m (where "
           "the solvers search). Peers, on the same particles:", "",
           "- **CubicSpline loop**: a plain Python loop over particles, each building one "
           "`scipy.interpolate.CubicSpline` (clamped: zero end velocity) through all 9 knots for the 3 "
           "joints plus two unit columns; by linearity the two end accelerations give a 2×2 solve per "
           "joint that places the virtual knots (zero end acceleration), and objective, jerk integral "
           "and the exact maxima of |v|, |a|, |jerk| follow from the piecewise cubic's coefficients. It "
           "uses none of our code and computes the same numbers: largest relative difference from "
           f"`evaluate` {thr['peer_diff'][0]:.1e} (objective), {thr['peer_diff'][1]:.1e} (constraints), "
           "on 200 particles.",
           "- **evaluate-per-particle loop**: our own `evaluate` called on one particle at a time: the "
           "cost of per-call overhead without vectorisation.", ""]
    body = []
    for r in thr["rows"]:
        body.append([r["P"], f"{r['vec_rate']:,.0f}", f"{r['vec_rate_median']:,.0f}", f"{r['vec_rate_cpu']:,.0f}",
                     fmt_s(r["vec_call_s"]), f"{r['cs_rate']:,.0f}", f"{r['vec_rate'] / r['cs_rate']:,.0f}×",
                     f"{r['ev_rate']:,.0f}", f"{r['vec_rate'] / r['ev_rate']:,.0f}×"])
    out.append(table(["swarm size P", "evaluate /s (best wall)", "(median wall)", "(CPU time)", "one call (wall)",
                      "CubicSpline loop /s", "evaluate ÷ CubicSpline loop", "per-particle loop /s",
                      "evaluate ÷ per-particle loop"], body))
    loop_max = max(r["loop_particles"] for r in thr["rows"])
    if loop_max < thr["rows"][-1]["P"]:
        out += ["", f"(The loops ran on at most the first {loop_max} particles of a swarm; a loop's rate does "
                "not depend on the swarm size.)"]
    rate = next((r["vec_rate"] for r in thr["rows"] if r["P"] == 400), math.nan)
    rate_cpu = next((r["vec_rate_cpu"] for r in thr["rows"] if r["P"] == 400), math.nan)
    fixed, per, per_big = throughput.cost_model(thr["rows"])
    need = (400 / GOAL_RATE - fixed) / 400
    at400 = fixed + 400 * per
    big = thr["rows"][-1]["P"]
    rows = problem.block_rows(big)
    blocks = -(-big // rows)
    out += ["", f"Cost model (CPU times of P = {thr['rows'][0]['P']} and {thr['rows'][1]['P']}): one call costs "
            f"about {fmt_s(fixed)} fixed (the NumPy calls' own overhead, paid once per call whatever P) plus "
            f"{per * 1e6:.2f} µs per particle (arithmetic and memory traffic). At P = 400 that is "
            f"{fixed / at400 * 100:.0f}% fixed and {400 * per / at400 * 100:.0f}% per particle; 1,000,000/s "
            "there means 400 µs per call, i.e. "
            + (f"{need * 1e6:.2f} µs per particle at this fixed cost." if need > 0 else
               "less than the fixed cost alone.")
            + f" At P = {big} a particle costs {per_big * 1e6:.2f} µs "
            f"({per_big / per:.1f}× the per-particle cost above): "
            f"`evaluate` goes in {blocks} blocks of {rows} particles, so that every temporary "
            f"stays below glibc's 128 KiB mmap threshold (`problem.BLOCK_ELEMENTS`; one block of {big} would "
            "pay a page fault per fresh page of every temporary, about half the rate), and each block pays "
            f"the fixed cost again ({fmt_s(blocks * fixed)} of the call).",
            "", "Where one `evaluate` at P = 400 spends its time (each stage timed on its own, best of k):", ""]
    tot_cpu = stages[-1][2]
    out.append(table(["stage", "wall", "CPU", "share of evaluate (CPU)"],
                     [[name, fmt_s(w), fmt_s(c), f"{c / tot_cpu * 100:.0f}%"] for name, w, c in stages]))
    out.append("")
    ok = rate >= GOAL_RATE
    out.append(f"**Goal: ≥ {GOAL_RATE:,} particle-evaluations per second at P = 400 — "
               + (f"met: {rate:,.0f}/s.**" if ok else
                  f"missed: {rate:,.0f}/s (best wall time), {rate / GOAL_RATE * 100:.0f}% of the goal, "
                  f"{GOAL_RATE / rate:.2f}× short; by CPU time {rate_cpu:,.0f}/s "
                  f"({rate_cpu / GOAL_RATE * 100:.0f}%). Profile below.**"))
    return "\n".join(out), rate, rate_cpu


def section_profiles(profiles: list[tuple[str, str, str]]) -> str:
    out = ["## Profiles", ""]
    for title, why, text in profiles:
        out += [f"### {title}", "", why, "", "```", text, "```", ""]
    return "\n".join(out)


# ---------------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "reports" / "benchmarks.md"), help="Markdown report to write")
    ap.add_argument("--quick", action="store_true", help="smoke run: 2 seeds, fewer repeats, smaller loop peers")
    ap.add_argument("--seeds", type=int, help="seeds in the peer comparison (default 5, --quick 2)")
    ap.add_argument("--kt", type=float, nargs="+", default=[1.0, 0.5, 0.0],
                    help="weightings in the peer comparison (default 1 0.5 0)")
    ap.add_argument("--env", help="environment file (default: the package's environment.toml)")
    ap.add_argument("--profile", action="store_true", help="show the profiles even when the goals are met")
    ap.add_argument("--blas-threads", type=int, default=1,
                    help="OpenBLAS threads (default 1: SLSQP's small dense solves run several times slower "
                         "with 2 threads on this 2-core machine; 0 leaves the libraries' own setting)")
    args = ap.parse_args(argv)

    t_start = time.perf_counter()
    started = _dt.datetime.now().astimezone()
    load_start = load_average()
    if args.blas_threads > 0:
        set_blas_threads(args.blas_threads)
    info = machine()
    env = load(args.env)
    seed = env.seeds.default
    n_seeds = args.seeds or (2 if args.quick else 5)
    seeds = [seed + i for i in range(n_seeds)]
    repeats = 1 if args.quick else 3
    log(f"start: {'quick' if args.quick else 'full'} run, load average {load_start}, {info['cpu']}")

    # Warm-up: the first call pays for imports and first-touch allocations; no section should.
    problem0 = TimeJerkProblem.from_environment(env)
    problem0.evaluate(problem0.uniform_start()[None, :])

    log("section 1: the paper's Table 2")
    t2 = table2.run(env, seed, repeats=repeats)

    log("best-known optima (multi-start SLSQP) for every weighting")
    refs = {k: peers.multistart_reference(TimeJerkProblem.from_environment(env, k_t=k), env, seed)
            for k in dict.fromkeys(list(env.objective.k_t) + list(args.kt))}

    log("section 3: evaluate throughput")
    thr = throughput.measure(problem0, k=3 if args.quick else 7, loop_k=2 if args.quick else 3,
                             loop_max=400 if args.quick else 4000)
    stages = throughput.stages(problem0)

    probe = None
    if args.blas_threads > 0:
        log("BLAS thread probe")
        probe = peers.blas_probe(env, args.kt[0], seed, threads=(args.blas_threads, 2 if args.blas_threads == 1 else 1))
        set_blas_threads(args.blas_threads)

    log(f"section 2: peers, K_T in {args.kt}, seeds {seeds}")
    runs = peers.compare(env, args.kt, seeds)
    sensitivity = peers.penalty_sensitivity(env, args.kt[0], seed)

    text1, total, total_cpu = section_table2(t2, refs, repeats, seed)
    text3, rate, rate_cpu = section_throughput(problem0, thr, stages)
    profiles = []
    if total >= table2.GOAL_TOTAL_S or args.profile:
        log("profiling Table 2")
        text, share = throughput.profile(lambda: table2.profile_run(env, seed), top=15,
                                         share_of=("problem.py", "evaluate"))
        profiles.append(("Table 2 (all five weightings, once)",
                         f"Solver time {fmt_s(total)} against the goal {table2.GOAL_TOTAL_S:g} s; top entries by "
                         f"internal time. {share * 100:.0f}% of the profiled time is inside `problem.evaluate` "
                         f"({sum(r.nfev for r in t2):,} particle-evaluations in {len(t2)} runs), the rest is the "
                         "swarm update and the augmented-Lagrange bookkeeping around it.", text))
    if rate < GOAL_RATE or args.profile:
        log("profiling evaluate at P = 400")
        H = throughput.swarm(problem0, 400, 0)
        text, _ = throughput.profile(lambda: [problem0.evaluate(H) for _ in range(2000)], top=15)
        profiles.append(("`problem.evaluate` at P = 400 (2000 calls)",
                         f"{rate:,.0f} particle-evaluations/s against the goal {GOAL_RATE:,}/s; top entries by "
                         "internal time (cProfile sees Python functions only: the NumPy work inside "
                         "`spline.solve` and `Knots.extrema` is their own time; the stage table and cost model "
                         "of section 3 split it further).", text))
    load_end = load_average()
    elapsed = time.perf_counter() - t_start
    invocation = " ".join([".venv/bin/python", "benchmarks/run.py"] + [shlex.quote(a) for a in argv])

    doc = [
        "# Benchmarks",
        "",
        f"Generated {started:%Y-%m-%d %H:%M %Z} in {elapsed:.0f} s by `{invocation}`, at git {_git()}. "
        + ("**Quick smoke run** (fewer seeds and repeats): do not quote these numbers." if args.quick else
           "Every figure below was measured in this one run, on this machine."),
        "",
        section_machine(info, load_start, load_end, args.blas_threads, probe),
        "",
        "## Goals",
        "",
        table(["goal", "target", "measured (wall time)", "by CPU time", "met (wall time)"],
              [["Table 2, total ALCPSO solver time",
                f"< {table2.GOAL_TOTAL_S:g} s (paper: {table2.PAPER_TOTAL_S:.0f} s)",
                fmt_s(total), fmt_s(total_cpu),
                "yes" if total < table2.GOAL_TOTAL_S else f"no ({total / table2.GOAL_TOTAL_S:.2f}× the goal)"],
               ["`problem.evaluate` at P = 400", f"≥ {GOAL_RATE:,} /s", f"{rate:,.0f} /s", f"{rate_cpu:,.0f} /s",
                "yes" if rate >= GOAL_RATE else f"no ({rate / GOAL_RATE * 100:.0f}% of the goal)"]]),
        "",
        "The goals are judged on wall time, as asked. "
        + (f"Table 2's wall time was {total / total_cpu:.2f}× its CPU time: other processes took the CPU "
           f"for part of the run (load average {load_start} at the start), so the CPU-time column is the "
           "closer guess of an idle machine's wall time (still an upper bound)."
           if total > 1.1 * total_cpu else
           f"Wall and CPU time agree to within 10% (load average {load_start} at the start, on "
           f"{os.cpu_count()} cores): the timed work had a core to itself."),
        "",
        text1,
        "",
        section_peers(runs, refs, args.kt, seeds, sensitivity),
        "",
        text3,
        "",
    ]
    if profiles:
        doc += [section_profiles(profiles), ""]
    doc += ["## Reproduce", "", "From the repository root (`make bench` runs "
            "`.venv/bin/python benchmarks/run.py --out reports/benchmarks.md`):", "",
            "```", invocation, "```", ""]
    out = write_text(args.out, "\n".join(doc))
    log(f"wrote {out} in {elapsed:.0f} s (load average now {load_end})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
