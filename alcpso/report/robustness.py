"""The tables of a robustness study (07_robustness, ``benchmarks/quality.py``): every method over
many seeds against the paper's f and the best-known f per weighting.

The runs come from ``alcpso.study.robustness`` (columns ``alcpso.study.RECORD``); this module only
reads them. pandas is imported inside the functions.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from ..schema import Environment
from ..solvers.result import gap_percent
from ..study import run
from ..task import paper as _paper
from .runs import best_runs, gather_runs
from .tables import kt_value


def summarise(df, paper: Mapping[str, Mapping[float, float]] | None, best_known: Mapping[float, float]):
    """A row per (method, K_T): runs, feasible, ``<= paper`` (feasible runs with f at or below the
    paper's f for that method, ``paper = {method: {k_t: f}}``; missing where the paper has none),
    min/median/max f, median and max gap % to the best-known f, and the median wall time.

    f and gaps are over the feasible runs only: an infeasible run's lower f is not a better answer.
    """
    import pandas as pd

    paper = paper or {}
    rows = {}
    for (method, k), g in df.groupby(["method", "k_t"], sort=False):
        f_paper = float(paper.get(method, {}).get(k, math.nan))
        f_best = float(best_known.get(k, math.nan))
        ok = g[g["feasible"].astype(bool)]
        f = ok["objective"].to_numpy(float)
        gap = gap_percent(f, f_best)
        some = len(f) > 0
        rows[(method, k)] = {
            "runs": len(g), "feasible": len(ok),
            "<= paper": pd.NA if math.isnan(f_paper) else int((f <= f_paper).sum()),
            "f paper": f_paper, "f best-known": f_best,
            "gap paper %": gap_percent(f_paper, f_best),
            "f min": f.min() if some else math.nan, "f median": float(np.median(f)) if some else math.nan,
            "f max": f.max() if some else math.nan,
            "gap median %": float(np.median(gap)) if some else math.nan,
            "gap max %": gap.max() if some else math.nan,
            "wall median (s)": float(g["wall_s"].median()),
        }
    out = pd.DataFrame.from_dict(rows, orient="index")
    if len(out):
        out.index = pd.MultiIndex.from_tuples(out.index, names=["method", "K_T"])
        out = out.astype({"runs": int, "feasible": int, "<= paper": "Int64"})
    return out


def paper_objectives() -> dict[str, dict[float, float]]:
    """{method: {k_t: f}} from the paper's Tables 2 (ALCPSO), 3 (interior penalty) and 4 (SQP)."""
    out = {}
    for method, number in _paper.TABLE_OF_METHOD.items():
        row = _paper.table(number).loc["objective"]
        out[method] = {kt_value(c): float(v) for c, v in row.items() if c.startswith("kt_") and v == v}
    return out


def best_objectives(env: Environment, k_ts: Iterable[float], runs_dir: str | Path | None = None,
                    seed: int | None = None) -> tuple[dict[float, float], dict[float, str]]:
    """The best feasible f per weighting of one environment, and where it came from: what a
    robustness study measures its gaps against.

    Read from ``runs_dir`` (the runs of notebooks 03-05, the same best-known as 06_summary's) where
    it holds a feasible run of that weighting, so nothing is computed twice; otherwise a multi-start
    SQP run here (seed: [seeds] default).
    """
    k_ts = [float(k) for k in k_ts]
    best, source = {}, {}
    if runs_dir is not None and Path(runs_dir).is_dir():
        table, found_by = best_runs(gather_runs(runs_dir, k_ts))
        for label, method in found_by.items():
            best[kt_value(label)] = float(table.at["objective", label])
            source[kt_value(label)] = f"runs/ ({method})"
    for k in k_ts:
        if k not in best:
            r = run(env, "multistart", k, env.seeds.default if seed is None else seed)
            if r["feasible"]:
                best[k], source[k] = r["objective"], "multistart (computed here)"
    return best, source
