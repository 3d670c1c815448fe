"""The paper's Table 2 re-run: ALCPSO with the paper's settings, one seed, the five weightings.

The paper's figures come from the package's copy (``alcpso.task.paper.table(2)``, data/paper/table2.csv);
the values printed in the paper are also written out here, and ``paper_table`` says if the two
disagree, so a slip in either shows up in the report instead of silently moving a ratio.
"""

from __future__ import annotations

import dataclasses
import statistics
import time

from common import log

from alcpso.schema import Environment
from alcpso.solvers import solve
from alcpso.task.problem import TimeJerkProblem

# Lu et al. 2017, Table 2 (ALCPSO, alpha = 100): K_T -> (min f(h), sum h_i, jerk integral, Time (sec)).
# The times are MATLAB's, on a machine the paper does not describe.
PAPER = {
    1.0: (84.4568, 28.1523, 22.6147, 82.125),
    0.8: (106.508, 37.1587, 0.8664, 33.130),
    0.5: (81.7840, 45.4748, 0.2714, 30.369),
    0.2: (41.1919, 57.1754, 0.0861, 29.0513),
    0.0: (6.783, 60.0000, 0.0678, 40.212),
}
PAPER_TOTAL_S = sum(v[3] for v in PAPER.values())   # 215 s
GOAL_TOTAL_S = 1.0


def paper_table() -> tuple[dict, str]:
    """K_T -> (f, sum h, jerk integral, time) from the package's data, and a note ('' if all agree)."""
    try:
        from alcpso.task.paper import table
        df = table(2)
        data = {k: tuple(float(df.loc[row, f"kt_{k:g}"]) for row in ("objective", "sum_h", "jerk_integral", "time_s"))
                for k in PAPER}
    except Exception as exc:  # any error: the printed values below still make a report
        return dict(PAPER), (f"alcpso.task.paper.table(2) unavailable ({type(exc).__name__}: {exc}); "
                             "used the values in benchmarks/table2.py")
    bad = [k for k in PAPER if any(abs(a - b) > 1e-9 * max(1.0, abs(b)) for a, b in zip(data[k], PAPER[k]))]
    note = (f"data/paper/table2.csv and the values in benchmarks/table2.py disagree for K_T = "
            f"{', '.join(f'{k:g}' for k in bad)}; the package's data are used" if bad else "")
    return data, note


@dataclasses.dataclass(frozen=True)
class Row:
    k_t: float
    objective: float
    total_time: float
    jerk_integral: float
    max_violation: float
    feasible: bool
    nfev: int
    generations: int
    wall_best: float          # solver's own wall_s, best over repeats (the same seed: the same run)
    wall_median: float
    cpu_best: float           # process CPU time of the best repeat's call: what other load cannot inflate
    message: str


def run(env: Environment, seed: int, repeats: int = 3) -> list[Row]:
    """ALCPSO per weighting of [objective] k_t; each run repeated to time it (results are identical)."""
    rows = []
    for k_t in env.objective.k_t:
        problem = TimeJerkProblem.from_environment(env, k_t=k_t)
        results, cpus = [], []
        for _ in range(repeats):
            c0 = time.process_time()
            results.append(solve(problem, "alcpso", env, seed=seed))
            cpus.append(time.process_time() - c0)
        r = results[0]
        if any(x.h.tobytes() != r.h.tobytes() for x in results):
            raise RuntimeError(f"ALCPSO is not reproducible for K_T = {k_t}: same seed, different h")
        walls = [x.wall_s for x in results]
        best = min(range(repeats), key=walls.__getitem__)
        rows.append(Row(k_t, r.objective, r.total_time, r.jerk_integral, r.max_violation, r.feasible, r.nfev,
                        len(r.history.multipliers), walls[best], statistics.median(walls), cpus[best], r.message))
        log(f"table 2 K_T={k_t:g}: f={r.objective:.6g} (paper {PAPER.get(k_t, (float('nan'),))[0]}), "
            f"{min(walls) * 1e3:.0f} ms, {r.nfev} evaluations")
    return rows


def profile_run(env: Environment, seed: int) -> None:
    """The whole table once (the function cProfile watches when the goal is missed)."""
    for k_t in env.objective.k_t:
        solve(TimeJerkProblem.from_environment(env, k_t=k_t), "alcpso", env, seed=seed)
