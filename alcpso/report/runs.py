"""The run files: what notebooks 03-05 write (``runs/{method}_{kt_label}.json``, one per solver run)
and 06_summary and 07_robustness read back. This module is the one place that knows their names and
their fields, so a notebook that writes runs and one that reads them cannot drift apart."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..solvers import METHODS
from ..task import paper
from .tables import _column, comparison, h_column, kt_label, kt_value, results_table


def run_path(runs_dir: str | Path, method: str, k_t: float) -> Path:
    """Where the run of ``method`` at weighting ``k_t`` lives in a runs folder."""
    return Path(runs_dir) / f"{method}_{kt_label(k_t)}.json"


def save_run(path: str | Path, result, **extra) -> Path:
    """A Result's record as JSON (with its constraint values), for 06_summary to gather;
    ``path`` is ``run_path(runs_dir, result.method, result.k_t)``."""
    from ..base.outputs import write_text

    data = result.record()
    data.update(g=np.asarray(result.g).tolist(), constraint_names=list(result.constraint_names), **extra)
    return write_text(path, json.dumps(data, indent=1) + "\n")


def load_run(path: str | Path) -> dict:
    """A run saved by ``save_run`` (read with the input size cap)."""
    from ..base.inputs import read_bytes

    return json.loads(read_bytes(path, "run file"))


def run_column(run: Mapping[str, Any], label: str):
    """A saved run as a results-table column, the same rows as result_column."""
    return _column(run["h"], float(run["total_time"]), float(run["jerk_integral"]), float(run["objective"]),
                   float(run["max_violation"]), label, nit=float(run["nit"]), nfev=float(run["nfev"]),
                   time_s=float(run["wall_s"]))


def gather_runs(runs_dir: str | Path, k_t_values) -> dict[str, Any]:
    """{method: table} from ``runs/<method>_kt_<K_T>.json``; a missing run is a missing column, and
    a method with no run here (its notebook has not run in this output folder) is a missing key."""
    runs_dir = Path(runs_dir)
    tables = {}
    for method in METHODS:
        cols = [run_column(load_run(f), kt_label(k)) for k in k_t_values
                if (f := run_path(runs_dir, method, k)).is_file()]
        if cols:
            tables[method] = results_table(cols)
    return tables


def best_runs(runs: Mapping[str, Any]):
    """Per weighting, the feasible run with the lowest f over all methods, which is the best-known
    optimum of this output folder: (table, {label: method}); the table is None where no run is feasible.
    (``best_objectives`` gives the same f per weighting, computing it where no run is there.)"""
    labels = sorted({c for t in runs.values() for c in t.columns}, key=lambda c: -kt_value(c))
    cols, found_by = [], {}
    for label in labels:
        candidates = [(float(t.at["objective", label]), m) for m, t in runs.items()
                      if label in t.columns and t.at["feasible", label] > 0]
        if candidates:
            _, method = min(candidates)
            cols.append(runs[method][label])
            found_by[label] = method
    return (results_table(cols) if cols else None), found_by


def summaries(runs: Mapping[str, Any], best, found_by: Mapping[str, str], problem_for,
              with_paper: bool = True) -> dict[str, Any]:
    """06_summary's tables: Tables 2, 3, 4 against the best-known optimum, and the best-known itself.

    ``problem_for(k_t)`` gives the problem of a weighting, to evaluate the paper's own h;
    ``with_paper`` (``paper.is_papers_task(env)``) adds the paper's columns, which mean something only
    for the paper's own task.
    """
    import pandas as pd

    out = {}
    for method, number in paper.TABLE_OF_METHOD.items():
        if method not in runs:
            continue
        printed = paper.table(number) if with_paper else None
        recomputed = None
        if printed is not None and "h1" in printed.index:
            cols = [h_column(problem_for(kt_value(label)), paper.h(number, label), label)
                    for label in runs[method].columns if label in printed.columns]
            recomputed = results_table(cols) if cols else None
        out[f"summary_table{number}"] = comparison(printed, runs[method], best, recomputed)
    if best is None:
        return out
    h_rows = [r for r in best.index if r[0] == "h" and r[1:].isdigit()]
    rows = {kt_value(label): {"f best-known": best.at["objective", label], "found by": found_by[label],
                              "Σh": best.at["sum_h", label], "jerk": best.at["jerk_integral", label],
                              **{r: best.at[r, label] for r in h_rows}}
            for label in best.columns}
    df = pd.DataFrame.from_dict(rows, orient="index")
    df.index.name = "K_T"
    out["summary_best_known"] = df
    return out


# Which notebook writes the runs behind each summary table, for a partial output folder.
SUMMARY_SOURCES = {"summary_table2": "03_alcpso", "summary_table3": "04_interior_penalty",
                   "summary_table4": "05_sqp", "summary_best_known": "03_alcpso, 04_interior_penalty or 05_sqp"}


def summary_view(summaries: Mapping[str, Any], name: str, digits: int = 4):
    """A summary table as 06_summary shows it (a column per weighting), or, where its runs are not in
    this output folder (``alcpso reproduce --only`` into a fresh one), a line saying what to run."""
    if name not in summaries:
        return f"{name}: no runs here; run {SUMMARY_SOURCES[name]} with this out_dir first"
    df = summaries[name].round(digits)
    return df if name == "summary_best_known" else df.T
