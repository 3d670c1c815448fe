"""The benchmark suite's tables and figures (08_benchmark_suite): every method and peer on every task
of ``data/problems/``, measured against the best-known f of each (task, K_T).

A run's ``trace`` ([nfev, seconds, best feasible f] at each improvement, ``alcpso.peers.run``) says
when it first came within a relative precision of the best-known f; from those first hits come
success rates, COCO-style ECDFs (the fraction of (run, precision) pairs reached within a budget of
evaluations or seconds) and Dolan-Moré performance profiles (the fraction of problems a method
solves within a factor tau of the fastest method on that problem). pandas and matplotlib are
imported inside the functions.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .figures import pyplot

PRECISIONS = (1e-2, 1e-3, 1e-4)           # within 1 %, 0.1 %, 0.01 % of the best-known f
# Sizes of the benchmark. tasks None: every suite task; peer_budget: evaluations per interval of h
# for each peer; overrides: settings changes for every task (multi-start's 64 starts cost minutes
# on the 50-interval circle, so the smaller sizes use fewer).
SIZES: dict[str, dict[str, Any]] = {
    "tiny": {"tasks": ["paper", "random_6x10"], "weightings": [1.0], "seeds": 1, "peer_budget": 100,
             "overrides": {"sqp": {"starts": 3}, "alcpso": {"k_max": 20, "nu_max": 5},
                           "penalty": {"k_max": 20, "nu_max": 5}}},
    "quick": {"tasks": None, "weightings": [1.0, 0.0], "seeds": 1, "peer_budget": 200,
              "overrides": {"sqp": {"starts": 4}}},
    "full": {"tasks": None, "weightings": [1.0, 0.5, 0.0], "seeds": 5, "peer_budget": 2000, "overrides": {}},
}


def size(name: str) -> dict[str, Any]:
    """One of SIZES by name (an unknown name is an InputError naming the choices).

    Examples
    --------
    >>> from alcpso.report import suite
    >>> suite.size("tiny")["seeds"]
    1
    """
    from ..base.errors import InputError

    if name not in SIZES:
        raise InputError(f"size must be one of {', '.join(SIZES)}, got {name!r}")
    return SIZES[name]


def tasks(names: Sequence[str] | None = None, overrides: Mapping[str, Mapping[str, Any]] | None = None):
    """{stem: Environment} of the suite's task files (``names`` None: all), with ``overrides`` on the
    settings sections of each, validated as the file is.

    Examples
    --------
    >>> from alcpso.report import suite
    >>> list(suite.tasks(["paper"]))
    ['paper']
    """
    from ..task import problems
    from ..task.environment import load as load_environment

    files = {p.stem: p for p in problems.suite()}
    chosen = list(files) if names is None else list(names)
    from ..base.errors import InputError

    for n in chosen:
        if n not in files:
            raise InputError(f"tasks: no suite task {n!r} (choose from {', '.join(files)})")
    return {n: load_environment(files[n], overrides or {}) for n in chosen}


def best_known_frame(runs, reference: str | Path | None = None) -> Any:
    """Best-known f per (problem, k_t), the frame that ``hits`` measures against: the lowest of the
    reference's (``alcpso.task.problems.best_known_objectives()``, from ``data/problems/best_known.csv``,
    when it has the pair) and the feasible runs here, with where it came from.

    Returns
    -------
    pandas.DataFrame indexed by (problem, k_t) with columns ``f`` and ``source``.

    Examples
    --------
    >>> import pandas as pd
    >>> from alcpso.report import suite
    >>> runs = pd.DataFrame({"problem": ["a", "a"], "method": ["x", "y"], "k_t": [1.0, 1.0],
    ...                      "objective": [2.0, 1.5], "feasible": [True, False]})
    >>> float(suite.best_known_frame(runs, reference="/nonexistent").loc[("a", 1.0), "f"])
    2.0
    """
    import pandas as pd

    out: dict[tuple, tuple[float, str]] = {}
    for (p, k), g in runs[runs["feasible"].astype(bool)].groupby(["problem", "k_t"], sort=False):
        i = g["objective"].idxmin()
        out[(p, float(k))] = (float(g.at[i, "objective"]), f"this benchmark ({g.at[i, 'method']})")
    for (p, k), f in _reference(reference).items():
        if (p, k) in out and f < out[(p, k)][0]:
            out[(p, k)] = (f, "data/problems/best_known.csv")
    df = pd.DataFrame([{"problem": p, "k_t": k, "f": f, "source": s} for (p, k), (f, s) in out.items()])
    if not len(df):
        return pd.DataFrame(columns=["f", "source"], index=pd.MultiIndex.from_tuples([], names=["problem", "k_t"]))
    return df.set_index(["problem", "k_t"])


def _reference(path) -> dict[tuple[str, float], float]:
    """{(problem, k_t): f}: ``alcpso.task.problems.best_known_objectives()`` (path None), or a CSV with columns
    task (or problem), k_t and objective; {} when there is none."""
    if path is None:
        from ..task import problems

        try:
            return problems.best_known_objectives()
        except Exception:  # any error: no reference file shipped: the runs here are the reference
            return {}
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        return {}
    df = pd.read_csv(path, comment="#")
    name = "task" if "task" in df.columns else "problem"
    if not {name, "k_t", "objective"} <= set(df.columns):
        return {}
    return {(str(p), float(k)): float(f) for p, k, f in zip(df[name], df["k_t"], df["objective"])}


def hits(runs, best, precisions: Sequence[float] = PRECISIONS):
    """A row per (run, precision): the evaluations and seconds at which the run's best feasible f
    first came within ``precision`` (relative) of the best-known f; inf when it never did.

    Examples
    --------
    >>> import pandas as pd
    >>> from alcpso.report import suite
    >>> runs = pd.DataFrame({"problem": ["a"], "method": ["x"], "k_t": [1.0], "seed": [1],
    ...                      "objective": [1.0], "feasible": [True], "trace": ["[[10, 0.5, 1.5], [40, 2.0, 1.0]]"]})
    >>> best = suite.best_known_frame(runs, reference="/nonexistent")
    >>> suite.hits(runs, best, [1e-2, 0.6])[["precision", "nfev", "seconds"]].values.tolist()
    [[0.01, 40.0, 2.0], [0.6, 10.0, 0.5]]
    """
    import pandas as pd

    rows = []
    for r in runs.itertuples():
        f_best = float(best.at[(r.problem, float(r.k_t)), "f"]) if (r.problem, float(r.k_t)) in best.index else math.nan
        trace = np.array(json.loads(r.trace) if isinstance(r.trace, str) else [], dtype=float).reshape(-1, 3)
        for prec in precisions:
            target = f_best + prec * abs(f_best)
            reached = np.flatnonzero(trace[:, 2] <= target) if math.isfinite(target) else []
            i = reached[0] if len(reached) else None
            rows.append({"problem": r.problem, "method": r.method, "k_t": float(r.k_t), "seed": int(r.seed),
                         "precision": prec, "nfev": trace[i, 0] if i is not None else math.inf,
                         "seconds": trace[i, 1] if i is not None else math.inf})
    return pd.DataFrame(rows, columns=["problem", "method", "k_t", "seed", "precision", "nfev", "seconds"])


def success(runs, best, precision: float = 1e-3):
    """Success rate (feasible answer within ``precision`` of the best-known f) per method (rows) and
    task (columns), over its weightings and seeds, and ``all`` over every task.

    Examples
    --------
    >>> import pandas as pd
    >>> from alcpso.report import suite
    >>> runs = pd.DataFrame({"problem": ["a", "a"], "method": ["x", "x"], "k_t": [1.0, 1.0],
    ...                      "objective": [1.0, 1.5], "feasible": [True, True]})
    >>> float(suite.success(runs, suite.best_known_frame(runs, reference="/nonexistent")).at["x", "all"])
    0.5
    """
    ok = _solved(runs, best, precision)
    table = ok.groupby([runs["method"], runs["problem"]], sort=False).mean().unstack("problem")
    table["all"] = ok.groupby(runs["method"], sort=False).mean()
    table.index.name, table.columns.name = "method", None
    return table


def _solved(runs, best, precision: float):
    """Per run: feasible, no error, and f within precision of the best-known f of its (problem, K_T)."""
    f_best = np.array([best.at[(p, float(k)), "f"] if (p, float(k)) in best.index else np.nan
                       for p, k in zip(runs["problem"], runs["k_t"])], dtype=float)
    f = runs["objective"].to_numpy(float)
    return (runs["feasible"].astype(bool) & (f <= f_best + precision * np.abs(f_best))).astype(float)


def success_by_precision(runs, best, precisions: Sequence[float] = PRECISIONS):
    """Success rate per method (rows) at each precision (columns), over every task, weighting, seed."""
    import pandas as pd

    return pd.DataFrame({f"within {100 * p:g} %": _solved(runs, best, p).groupby(runs["method"], sort=False).mean()
                         for p in precisions}).rename_axis("method")


def ecdf_figure(hit_table, labels: Mapping[str, str] | None = None):
    """COCO-style runtime ECDFs: the fraction of (run, precision) pairs reached (y) within a budget
    of evaluations (left) and seconds (right), log x, a line per method over every task.

    Examples
    --------
    >>> import pandas as pd
    >>> from alcpso.report import suite
    >>> h = pd.DataFrame({"method": ["x", "x"], "nfev": [10.0, float("inf")], "seconds": [0.1, float("inf")]})
    >>> len(suite.ecdf_figure(h).axes)
    2
    """
    plt = pyplot()
    labels = labels or {}
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    for ax, measure, unit in zip(axes, ("nfev", "seconds"), ("evaluations", "seconds")):
        finite = hit_table[measure][np.isfinite(hit_table[measure])]
        lo = max(float(finite.min()) if len(finite) else 1.0, 1e-6)
        hi = float(finite.max()) if len(finite) else 10.0
        for method, g in hit_table.groupby("method", sort=False):
            x = np.sort(g[measure].to_numpy(float))
            x = x[np.isfinite(x)]
            y = np.arange(1, len(x) + 1) / len(g)
            ax.step(np.r_[lo, x, hi * 1.5], np.r_[0.0, y, y[-1] if len(y) else 0.0], where="post",
                    label=labels.get(method, method))
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(_null_formatter())
        ax.set_ylim(0, 1.02)
        ax.set_xlabel(f"{unit} to reach the target (log)")
        ax.set_ylabel("fraction of (run, target) pairs")
        ax.grid(True, which="both", alpha=0.3)
    targets = ", ".join(f"{100 * p:g} %" for p in sorted(hit_table["precision"].unique(), reverse=True)) \
        if "precision" in hit_table else ""
    axes[0].set_title(f"Runtime ECDF, evaluations (targets: {targets} of best-known)", fontsize=10)
    axes[1].set_title("Runtime ECDF, seconds", fontsize=10)
    axes[1].legend(loc="lower right", fontsize=8)
    return fig


def profile(hit_table, measure: str = "seconds", precision: float = 1e-3):
    """Dolan-Moré ratios: per problem (task, K_T, seed) and method, the cost to reach ``precision``
    over the least cost of any method on that problem (inf: never reached). Returns a DataFrame
    (problems x methods).
    """
    h = hit_table[np.isclose(hit_table["precision"], precision)]
    cost = h.pivot_table(index=["problem", "k_t", "seed"], columns="method", values=measure, aggfunc="min",
                         sort=False)
    cost = cost[list(dict.fromkeys(h["method"]))]
    least = cost.min(axis=1).replace(0.0, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = cost.div(least, axis=0)
    ratio[cost == 0.0] = 1.0
    return ratio.fillna(np.inf)


def profile_figure(hit_table, precision: float = 1e-3, labels: Mapping[str, str] | None = None):
    """Performance profiles for evaluations (left) and seconds (right): rho_s(tau), the fraction of
    problems that method s solves within a factor tau of the best method on each (log2 tau).

    Examples
    --------
    >>> import pandas as pd
    >>> from alcpso.report import suite
    >>> h = pd.DataFrame({"problem": ["a", "a"], "k_t": [1.0, 1.0], "seed": [1, 1], "method": ["x", "y"],
    ...                   "precision": [1e-3, 1e-3], "nfev": [10.0, 20.0], "seconds": [0.1, 0.05]})
    >>> suite.profile(h, "nfev").values.tolist()
    [[1.0, 2.0]]
    """
    plt = pyplot()
    labels = labels or {}
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    for ax, measure, unit in zip(axes, ("nfev", "seconds"), ("evaluations", "seconds")):
        ratio = profile(hit_table, measure, precision)
        finite = ratio.to_numpy()[np.isfinite(ratio.to_numpy())]
        top = max(2.0, float(finite.max()) * 1.5) if finite.size else 2.0
        for method in ratio.columns:
            r = np.sort(ratio[method].to_numpy())
            r = r[np.isfinite(r)]
            y = np.arange(1, len(r) + 1) / len(ratio)
            ax.step(np.r_[1.0, r, top], np.r_[0.0, y, y[-1] if len(y) else 0.0], where="post",
                    label=labels.get(method, method))
        ax.set_xscale("log", base=2)
        ax.xaxis.set_minor_formatter(_null_formatter())
        ax.set_ylim(0, 1.02)
        ax.set_xlabel(f"tau: {unit} within a factor tau of the best method (log2)")
        ax.set_ylabel("fraction of problems")
        ax.grid(True, which="both", alpha=0.3)
        ax.set_title(f"Performance profile ({unit}, within {100 * precision:g} % of best-known)", fontsize=10)
    axes[1].legend(loc="lower right", fontsize=8)
    return fig


def _null_formatter():
    from matplotlib.ticker import NullFormatter

    return NullFormatter()
