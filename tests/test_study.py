"""alcpso.study: one run is a pure function of its arguments, a study is a map of it over a grid, and
the summary counts what it says it counts. Budgets are small to stay fast."""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from alcpso import report, study
from alcpso.task.environment import load
from alcpso.task.problem import TimeJerkProblem


@pytest.fixture(scope="module")
def env():
    e = load()
    return e.with_changes(alcpso=replace(e.alcpso, k_max=15, nu_max=4),
                          penalty=replace(e.penalty, k_max=15, nu_max=4), sqp=replace(e.sqp, starts=3))


def without_wall(df):
    return df.drop(columns="wall_s")


def test_run_is_a_flat_record_and_the_same_args_give_the_same_record(env):
    a, b = study.run(env, "alcpso", 0.5, 7), study.run(env, "alcpso", 0.5, 7)
    assert tuple(a) == study.RECORD
    a.pop("wall_s"), b.pop("wall_s")
    assert a == b
    assert study.run(env, "alcpso", 0.5, 8)["h"] != a["h"]
    e = TimeJerkProblem.from_environment(env, k_t=0.5).evaluate(np.array([a["h"]]))
    assert a["objective"] == e.objective[0] and a["feasible"] == (e.max_violation[0] <= 1e-4)
    assert all(type(v) in (str, float, int, bool, list) for v in a.values())


def test_robustness_shape_and_one_progress_line_per_run(env):
    lines = []
    df = study.robustness(env, ["alcpso", "penalty"], [1.0], [2017, 2018], progress=lines.append)
    assert df.shape == (4, len(study.RECORD)) and tuple(df.columns) == study.RECORD
    assert list(df["method"]) == ["alcpso", "alcpso", "penalty", "penalty"]
    assert list(df["seed"]) == [2017, 2018] * 2 and set(df["k_t"]) == {1.0}
    assert lines[0] == "study: 4 runs on this process" and len(lines) == 3          # a line per len(seeds) runs
    assert lines[1].startswith("study [2/4] environment alcpso K_T = 1 seed 2018: f = ")
    assert lines[2].startswith("study [4/4] environment penalty K_T = 1 seed 2018: f = ") and "left" in lines[2]
    assert study.robustness(env, ["alcpso"], [1.0], [], progress=lines.append).shape == (0, len(study.RECORD))


def test_a_process_pool_and_futures_give_the_same_frame_as_the_builtin_map(env):
    args = (env, ["alcpso", "penalty"], [1.0, 0.0], [3, 4])
    quiet = dict(progress=lambda line: None)
    here = study.robustness(*args, **quiet)
    with study.processes(2) as pool_map:                    # a spawned ProcessPoolExecutor's map
        pooled = study.robustness(*args, map=pool_map, **quiet)
    with ThreadPoolExecutor(2) as ex:                       # futures, as a Dask client's map returns them
        futures = study.robustness(*args, map=lambda f, *its: [ex.submit(f, *a) for a in zip(*its)], **quiet)
    pd.testing.assert_frame_equal(without_wall(here), without_wall(pooled))
    pd.testing.assert_frame_equal(without_wall(here), without_wall(futures))


def test_summarise_counts_on_a_hand_made_frame():
    rows = [  # method, k_t, objective, feasible
        ("alcpso", 1.0, 10.0, True), ("alcpso", 1.0, 11.0, True), ("alcpso", 1.0, 12.5, True),
        ("alcpso", 1.0, 9.0, False),                       # lower f, but infeasible: not counted
        ("alcpso", 0.5, 5.0, False), ("penalty", 1.0, 10.5, True)]
    df = pd.DataFrame([{"method": m, "k_t": k, "seed": i, "objective": f, "feasible": ok, "wall_s": 0.1 * i,
                        "h": [1.0]} for i, (m, k, f, ok) in enumerate(rows)])
    s = report.summarise(df, {"alcpso": {1.0: 12.0, 0.5: 6.0}}, {1.0: 10.0, 0.5: 5.0})
    assert list(s.index) == [("alcpso", 1.0), ("alcpso", 0.5), ("penalty", 1.0)]
    a = s.loc[("alcpso", 1.0)]
    assert (a["runs"], a["feasible"], a["<= paper"]) == (4, 3, 2)
    assert (a["f min"], a["f median"], a["f max"]) == (10.0, 11.0, 12.5)
    assert a["gap median %"] == pytest.approx(10.0) and a["gap max %"] == pytest.approx(25.0)
    assert a["gap paper %"] == pytest.approx(20.0) and a["wall median (s)"] == pytest.approx(0.15)
    b = s.loc[("alcpso", 0.5)]
    assert (b["runs"], b["feasible"], b["<= paper"]) == (1, 0, 0) and pd.isna(b["f median"])
    assert s.loc[("penalty", 1.0), "<= paper"] is pd.NA     # the paper has no value: not judged


def test_seeds_flat_and_paper(env):
    assert study.seeds(env) == list(range(env.seeds.default, env.seeds.default + env.seeds.robustness))
    assert study.seeds(env, 2) == [env.seeds.default, env.seeds.default + 1] and study.seeds(env, [5, 1]) == [5, 1]
    df = pd.DataFrame([{"method": "alcpso", "h": [1.0, 2.5]}, {"method": "penalty", "h": [3.0, 4.0]}])
    flat = study.flat(df)
    assert list(flat.columns) == ["method", "h1", "h2"]
    pd.testing.assert_frame_equal(study.unflat(flat), df)
    paper = report.paper_objectives()
    assert paper["alcpso"][0.8] == 106.508 and set(paper["penalty"]) == {1.0, 0.0}


def test_best_known_reads_the_runs_and_computes_what_is_missing(env, tmp_path):
    p = TimeJerkProblem.from_environment(env, k_t=1.0)
    from alcpso.solvers import solve

    report.save_run(tmp_path / "runs" / "sqp_kt_1.json", solve(p, "sqp", env))
    best, source = report.best_objectives(env, [1.0, 0.0], tmp_path / "runs")
    assert source == {1.0: "runs/ (sqp)", 0.0: "multistart (computed here)"}
    assert best[1.0] == report.load_run(tmp_path / "runs" / "sqp_kt_1.json")["objective"]
    assert best[0.0] == study.run(env, "multistart", 0.0, env.seeds.default)["objective"]


def test_import_stays_light():
    import subprocess
    import sys

    code = "import sys, alcpso.study; print([m for m in ('pandas', 'matplotlib', 'scipy') if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
