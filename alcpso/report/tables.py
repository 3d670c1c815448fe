"""Results tables: a row per quantity and a column per weighting (the paper's layout), the summary
tables that turn them round to put the paper's, our and the best-known numbers side by side, and
their Markdown. pandas is imported inside the functions, so ``import alcpso`` stays light."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..schema import Environment
from ..solvers.result import FEASIBILITY_TOL, gap_percent


def kt_label(k_t: float) -> str:
    """A weighting as a column label and file-name part, as in data/paper: ``kt_1``, ``kt_0.8``, ``kt_0``."""
    return f"kt_{float(k_t):g}"


def kt_value(label: str) -> float:
    """The K_T of a column label ``kt_<K_T>``."""
    return float(label.removeprefix("kt_"))


def quantity_index(intervals: int) -> list[str]:
    """Row names of a results table, as in data/paper/table2.csv: h1..hn, sum_h, jerk_integral, objective."""
    return [f"h{i + 1}" for i in range(intervals)] + ["sum_h", "jerk_integral", "objective"]


def _column(h, sum_h, jerk, objective, max_violation, label, **cost):
    import pandas as pd

    values = {f"h{i + 1}": float(v) for i, v in enumerate(h)}
    values.update(sum_h=sum_h, jerk_integral=jerk, objective=objective, max_violation=max_violation,
                  feasible=float(max_violation <= FEASIBILITY_TOL), **cost)
    return pd.Series(values, name=label, dtype=float)


def result_column(result, label: str | None = None):
    """One weighting's column: h, Σh, jerk integral, f, then feasibility and the solver's cost
    (``time_s`` is our solver wall time, beside the paper's "Time (sec)")."""
    return _column(result.h, result.total_time, result.jerk_integral, result.objective, result.max_violation,
                   label if label is not None else kt_label(result.k_t),
                   nit=float(result.nit), nfev=float(result.nfev), time_s=result.wall_s)


def h_column(problem, h, label: str):
    """The same column for a given h, evaluated by the problem (the initial h, the paper's h)."""
    h = np.asarray(h, dtype=float)
    e = problem.evaluate(h[None, :])
    return _column(h, float(e.total_time[0]), float(e.jerk_integral[0]), float(e.objective[0]),
                   float(e.max_violation[0]), label)


def results_table(columns):
    """Columns side by side (a row per quantity); the index is named ``parameter`` as in data/paper."""
    import pandas as pd

    df = pd.concat(list(columns), axis=1)
    df.index.name = "parameter"
    return df


def write_table(df, path: str | Path) -> Path:
    """CSV at full float precision (the tests re-evaluate the h it holds), written whole."""
    from ..base.outputs import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:
        df.to_csv(tmp, float_format="%.17g")
    return path


def read_table(path: str | Path):
    """A table written by ``write_table``, as a DataFrame (read with the input size cap)."""
    import io

    import pandas as pd

    from ..base.inputs import read_bytes

    return pd.read_csv(io.BytesIO(read_bytes(path, "table")), index_col=0)


def table1(ours, paper=None) -> Any:
    """Table 1: plan points per joint, ours from the inverse kinematics, the paper's, the difference.

    ``ours`` and ``paper`` are (joints, plan points) arrays in degrees (``paper`` None: ours alone, for
    a task that is not the paper's); columns are the paper's point numbers, where 2 and K + 1 are the
    virtual knots and hold no plan point.
    """
    import pandas as pd

    ours = np.asarray(ours, float)
    if paper is not None:
        paper = np.asarray(paper, float)
        if ours.shape != paper.shape:
            raise ValueError(f"plan points of shape {ours.shape} against the paper's {paper.shape}")
    k = ours.shape[1]
    numbers = [1] + list(range(3, k + 1)) + [k + 2]
    rows, index = [], []
    for j in range(ours.shape[0]):
        sources = [("ours", ours[j])]
        if paper is not None:
            sources += [("paper", paper[j]), ("difference", ours[j] - paper[j])]
        for name, values in sources:
            rows.append(values)
            index.append((j + 1, name))
    return pd.DataFrame(rows, index=pd.MultiIndex.from_tuples(index, names=["joint", "source"]),
                        columns=numbers)


def side_by_side(paper, ours):
    """Paper and ours interleaved per weighting (``kt_1 paper``, ``kt_1 ours``, ...), on our rows."""
    import pandas as pd

    parts = {}
    for label in ours.columns:
        if label in paper.columns:
            parts[f"{label} paper"] = paper[label]
        parts[f"{label} ours"] = ours[label]
    df = pd.concat(parts, axis=1)
    return df.loc[[r for r in ours.index if r in df.index]]


def comparison(paper, ours, best, paper_recomputed=None):
    """A row per weighting: the paper's, our and the best-known f, the gap of each to the best-known,
    the two parts of f, and our solver time beside the paper's "Time (sec)".

    Inputs are tables with a row per quantity and a column per weighting; ``paper`` None (not the
    paper's task) leaves the paper's columns out. ``paper_recomputed`` is the
    paper's own printed h evaluated by our problem (None where the paper prints no h, as in Table 4):
    it shows whether the paper's f and feasibility follow from its h under our reading of eq. (1).
    """
    import pandas as pd

    def get(df, key, label):
        if df is None or label not in df.columns or key not in df.index:
            return math.nan
        return float(df.at[key, label])

    rows = {}
    sources = (("paper", paper), ("ours", ours), ("best-known", best)) if paper is not None else \
        (("ours", ours), ("best-known", best))
    for label in ours.columns:
        f_best = get(best, "objective", label)
        row = {f"f {who}": get(df, "objective", label) for who, df in sources}
        if paper is not None:
            row["gap paper %"] = gap_percent(row["f paper"], f_best)
        row["gap ours %"] = gap_percent(row["f ours"], f_best)
        if paper_recomputed is not None:
            row["f at paper's h"] = get(paper_recomputed, "objective", label)
            row["violation at paper's h"] = get(paper_recomputed, "max_violation", label)
        for key, name in (("sum_h", "Σh"), ("jerk_integral", "jerk")):
            for who, df in sources:
                row[f"{name} {who}"] = get(df, key, label)
        row["feasible ours"] = bool(get(ours, "feasible", label) > 0)
        if paper is not None:
            row["time paper (s)"] = get(paper, "time_s", label)
        row["time ours (s)"] = get(ours, "time_s", label)
        rows[kt_value(label)] = row
    df = pd.DataFrame.from_dict(rows, orient="index")
    df.index.name = "K_T"
    return df


def markdown(df, digits: int = 4) -> str:
    """A table as GitHub Markdown (pandas' to_markdown needs the optional tabulate)."""
    def cell(v, column: str = "") -> str:
        if isinstance(v, (bool, np.bool_)):
            return "yes" if v else "no"
        if isinstance(v, (float, np.floating)):
            if math.isnan(v):
                return ""
            if "violation" in column:                 # tiny but meaningful: keep its magnitude
                return "0" if v == 0 else f"{v:.2g}"
            return f"{v:.{digits}f}"
        return str(v)

    head = [str(df.index.name or "")] + [str(c) for c in df.columns]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for idx, row in df.iterrows():
        label = f"{idx:g}" if isinstance(idx, (float, np.floating)) else str(idx)
        lines.append("| " + " | ".join([label] + [cell(v, str(c)) for c, v in zip(df.columns, row.tolist())]) + " |")
    return "\n".join(lines)


def summary_markdown(sections: Mapping[str, Any], env: Environment,
                     overrides: Mapping[str, Mapping[str, Any]] | None = None, with_paper: bool = True) -> str:
    """reports/summary.md: the summary tables in Markdown, with the date, environment and version;
    ``with_paper`` False (not the paper's task) titles it by the task and leaves the paper's notes out."""
    import datetime
    import platform
    from importlib import metadata

    try:
        version = metadata.version("alcpso")
    except metadata.PackageNotFoundError:  # a checkout that is not installed
        version = "(not installed)"
    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    a, p, s = env.alcpso, env.penalty, env.sqp
    budget = ("the environment's own (full)" if not overrides else "overrides " + ", ".join(
        f"{sec}.{k} = {v!r}" for sec, kv in overrides.items() for k, v in kv.items()))
    lines = [
        "# alcpso: reproduction of Lu et al. (2017)" if with_paper else f"# alcpso: {_environment_name(env)}",
        "",
        f"- date: {now}",
        f"- package: alcpso {version}; Python {platform.python_version()}, numpy {np.__version__}",
        f"- environment: `{env.source}`",
        f"- objective: alpha = {'auto' if env.objective.alpha is None else format(env.objective.alpha, 'g')}, K_T in "
        f"{{{', '.join(f'{k:g}' for k in env.objective.k_t)}}}; limits V = {_same(env.limits.velocity_deg_s)} deg/s, "
        f"A = {_same(env.limits.acceleration_deg_s2)} deg/s², J = {_same(env.limits.jerk_deg_s3)} deg/s³, "
        f"T_m = {env.limits.total_time_s:g} s",
        f"- ALCPSO: {a.particles} particles, k_max = {a.k_max}, nu_max = {a.nu_max}, r0 = {a.r0:g}, eps = {a.eps:g}; "
        f"interior penalty: {p.particles} particles, k_max = {p.k_max}, nu_max = {p.nu_max}, r0 = {p.r0:g}, "
        f"shrink = {p.shrink:g}; SQP: maxiter = {s.maxiter}, {s.starts} starts for the multi-start",
        f"- seed: {env.seeds.default}; budget: {budget}",
        "",
        "Gap = 100 (f − f_best) / f_best, against the best-known optimum: the lowest feasible f that any of "
        "our methods found for that weighting. " + (
            "\"f at paper's h\" is the paper's printed h evaluated by our problem. Our times are solver wall "
            "times on this machine; the paper's are its MATLAB times." if with_paper else
            "Times are solver wall times on this machine. This is not the paper's task, so the paper's "
            "columns are left out (docs/formulation.md)."),
    ]
    for title, df in sections.items():
        lines += ["", f"## {title}", "", markdown(df)]
    return "\n".join(lines) + "\n"


def _environment_name(env: Environment) -> str:
    """The task's file stem (``my_arm``); the label of one built in memory."""
    return Path(env.file if env.file is not None else env.label).stem


def _same(values) -> str:
    values = tuple(values)
    return f"{values[0]:g}" if len(set(values)) == 1 else "(" + ", ".join(f"{v:g}" for v in values) + ")"
