"""Solution quality over many seeds, to measure a setting choice: alcpso.study over the paper's problem or
another arm, with settings changed on the command line.

    .venv/bin/python benchmarks/quality.py [--method alcpso] [--method penalty] [--seeds 30] [--jobs 2]
                                           [--set [SECTION.]KEY=VALUE ...] [--problem paper|other] [--env FILE]

``--set`` changes a setting (``--set edge=reflect`` in the section of the first --method, or
``--set penalty.shrink=0.3``; values are TOML, a bare word is a string) and goes through the environment's
own validation, so each measured choice in environment.toml can be re-measured: run once without and
once with the ``--set``, and compare the tables. The best-known f is a multi-start SQP run of the same
environment; the paper column is the method's own table (2 for ALCPSO, 3 for the interior penalty).
Seeds are [seeds] default, default + 1, ...; wall times are per run, ``--jobs`` runs side by side.
Progress goes to stderr, the table (Markdown) to stdout. Run it as a script (``common`` is a sibling).
"""

from __future__ import annotations

import argparse
import sys
import time
import tomllib

import numpy as np
from common import log

from alcpso import report, schema, study
from alcpso.base.errors import InputError
from alcpso.task import environment


def other_raw() -> dict:
    """5 joints, 12 plan points, per-joint limits, T_m = 100 s (tests/test_solvers.py builds the same)."""
    k = np.arange(12)
    amp, ph = np.array([25.0, 40.0, 15.0, 30.0, 60.0]), np.array([0.0, 1.0, 2.0, 0.5, 1.5])
    c, freq = np.array([10.0, -30.0, 45.0, 0.0, -15.0]), np.array([1, 1, 2, 1, 3])
    W = np.round(c[:, None] + amp[:, None] * np.sin(2 * np.pi * k / 11 * freq[:, None] + ph[:, None]), 2)
    return {"waypoints": {"joints_deg": W.tolist()},
            "limits": {"velocity_deg_s": [8.0, 6.0, 10.0, 12.0, 15.0],
                       "acceleration_deg_s2": [6.0, 5.0, 8.0, 10.0, 12.0],
                       "jerk_deg_s3": [10.0, 8.0, 12.0, 15.0, 20.0], "total_time_s": 100.0},
            "objective": {"alpha": 100.0, "k_t": [1.0, 0.5, 0.0]}}


def parse_set(items: list[str], section: str) -> dict[str, dict]:
    """``[SECTION.]KEY=VALUE`` items as environment overrides {section: {key: value}}."""
    out: dict[str, dict] = {}
    for item in items:
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise InputError(f"--set needs [SECTION.]KEY=VALUE, got {item!r}")
        sec, _, name = key.rpartition(".")
        try:
            parsed = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            parsed = value
        out.setdefault(sec or section, {})[name] = parsed
    return out


def make_env(problem: str, env_path: str | None, overrides: dict) -> schema.Environment:
    """The environment to study, with the overrides merged before validation (as the notebooks do)."""
    if problem == "paper":
        return environment.load(env_path, overrides)
    raw = other_raw()
    for sec, values in overrides.items():
        raw[sec] = {**raw.get(sec, {}), **values}
    shown = ", ".join(f"{s}.{k}={v!r}" for s, kv in overrides.items() for k, v in kv.items())
    return environment.from_dict(raw, source="benchmarks/quality.py other problem", overrides=shown)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", action="append", choices=("alcpso", "penalty"),
                    help="repeat for several (default: alcpso)")
    ap.add_argument("--problem", choices=("paper", "other"), default="paper",
                    help="other: a 5-joint arm, 12 plan points, per-joint limits, K_T in 1, 0.5, 0")
    ap.add_argument("--env", default=None, help="environment file for --problem paper (default: environment.toml)")
    ap.add_argument("--seeds", type=int, default=None, help="default: [seeds] robustness")
    ap.add_argument("--jobs", type=int, default=None, help="worker processes (default: one per core)")
    ap.add_argument("--set", action="append", default=[], metavar="[SECTION.]KEY=VALUE")
    a = ap.parse_args(argv)
    methods = a.method or ["alcpso"]
    try:
        return run(a, methods)
    except InputError as e:                       # a bad --set, found by the environment or by a solver
        print(f"quality: {e}", file=sys.stderr)
        return 2


def run(a, methods) -> int:
    import pandas as pd

    env = make_env(a.problem, a.env, parse_set(a.set, methods[0]))
    k_ts = list(env.objective.k_t)
    seeds = study.seeds(env, a.seeds)
    t0 = time.perf_counter()
    best, _ = report.best_objectives(env, k_ts)                    # multi-start SQP of this environment
    log(f"best-known (multi-start SQP) for {len(k_ts)} weightings: {time.perf_counter() - t0:.1f} s")
    with study.processes(a.jobs) as pmap:
        runs = study.robustness(env, methods, k_ts, seeds, map=pmap, progress=log)
    paper = report.paper_objectives() if a.problem == "paper" else {}
    summary = report.summarise(runs, paper, best)
    nit = runs.groupby(["method", "k_t"])["nit"].median()
    summary["nit median"] = nit.rename_axis(summary.index.names).round().astype(int)   # aligned on (method, K_T)
    shown = summary.reset_index(level="method")
    shown["<= paper"] = shown["<= paper"].map(lambda n: "" if pd.isna(n) else int(n))
    print(f"{', '.join(methods)} on the {a.problem} problem; environment: {env.source}")
    for m in methods:
        print(f"[{m}] {getattr(env, m)}")
    print(f"{len(seeds)} seeds ({seeds[0]}..{seeds[-1]}); gaps in % of the best-known f, over the feasible runs\n")
    print(report.markdown(shown, digits=5))
    return 0


if __name__ == "__main__":
    sys.exit(main())
