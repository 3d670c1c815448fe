"""The notebooks through papermill: what their side files hold, that the committed copies are clean and
run with their own defaults, and that a failing notebook fails `alcpso reproduce` without touching the
earlier reports.

One small-budget `reproduce` run (every notebook, 03 once per weighting) is shared by the checks of the
side files; its numbers are recomputed here from the h they hold, so a table cannot drift from the
problem that produced it.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import nbformat
import numpy as np
import pandas as pd
import pytest

from alcpso import TimeJerkProblem, cli, load, report, reproduce, solve, study
from alcpso.models.paths import CirclePath
from alcpso.models.robot import PlanarArm
from alcpso.task import paper
from alcpso.task.ik import solve_ik

pytestmark = pytest.mark.slow  # every notebook through papermill

REPO = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = REPO / "notebooks"
NAMES = reproduce.NOTEBOOKS
SMALL = {"alcpso": {"k_max": 15, "nu_max": 4}, "penalty": {"k_max": 15, "nu_max": 4}, "sqp": {"starts": 3},
         "seeds": {"robustness": 2}}
# 07's defaults are a study (30 seeds x 10 runs), not a test: with its own defaults it runs 2 seeds here
NOT_DEFAULT = {"07_robustness": {"seeds": 2}, "08_benchmark_suite": {"size": "tiny"},
               "11_pareto": {"points": 3, "best_points": 0, "nsga_factors": [], "workers": 1},
               "13_tolerance": {"tolerances": [1.0], "tasks": ["paper_circle"], "max_plan_points": 40},
               "14_scaling": {"sizes": [8, 50]}}
ENV = load()
LABELS = [report.kt_label(k) for k in ENV.objective.k_t]


def snapshot(folder: Path) -> dict[str, str]:
    """Every file under folder (relative path -> sha256), the failed/ folder and the manifest left out."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()
            and p.relative_to(folder).parts[0] not in ("failed", reproduce.staging.MANIFEST)}


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """`alcpso reproduce --budget quick` with an even smaller budget, into a temporary folder."""
    out = tmp_path_factory.mktemp("reports")
    lines = []
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(reproduce.BUDGETS, "quick", SMALL)
        reproduce.run(out, budget="quick", log=lines.append)
    return out, lines


def problem(k_t: float) -> TimeJerkProblem:
    return TimeJerkProblem.from_environment(ENV, k_t=k_t)


def check_recomputed(table: pd.DataFrame, labels) -> None:
    """Each column's Σh, jerk integral, f and feasibility follow from its own h."""
    assert list(table.columns) == list(labels)
    h_rows = [f"h{i + 1}" for i in range(problem(1.0).intervals)]
    assert list(table.index[:len(h_rows) + 3]) == h_rows + ["sum_h", "jerk_integral", "objective"]
    for label in labels:
        h = table.loc[h_rows, label].to_numpy(float)
        e = problem(report.kt_value(label)).evaluate(h[None, :])
        np.testing.assert_allclose(table.at["sum_h", label], e.total_time[0], rtol=1e-12)
        np.testing.assert_allclose(table.at["jerk_integral", label], e.jerk_integral[0], rtol=1e-9)
        np.testing.assert_allclose(table.at["objective", label], e.objective[0], rtol=1e-9)
        assert table.at["feasible", label] == float(e.max_violation[0] <= 1e-4)


# ---------------------------------------------------------------------------------------------
# the committed notebooks


@pytest.mark.parametrize("name", NAMES)
def test_committed_notebook_is_clean(name):
    nb = nbformat.read(NOTEBOOK_DIR / f"{name}.ipynb", as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(not c.outputs and c.execution_count is None for c in code), "commit notebooks without outputs"
    tagged = [i for i, c in enumerate(nb.cells) if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1 and nb.cells[tagged[0]] is code[0], "one parameters cell, the first code cell"
    assert nb.metadata.kernelspec.name == reproduce.KERNEL
    import papermill

    declared = papermill.inspect_notebook(str(NOTEBOOK_DIR / f"{name}.ipynb"))
    assert {"env_path", "overrides", "out_dir"} <= set(declared)


def test_notebooks_run_with_their_own_defaults(tmp_path):
    """As in JupyterLab: top to bottom, defaults only, in order (06 gathers what 03-05 wrote)."""
    import papermill

    for name in NAMES:
        papermill.execute_notebook(str(NOTEBOOK_DIR / f"{name}.ipynb"), str(tmp_path / f"{name}.ipynb"),
                                   parameters=NOT_DEFAULT.get(name, {}), kernel_name=reproduce.KERNEL,
                                   cwd=str(tmp_path), progress_bar=False, extra_arguments=["--log-level=CRITICAL"])
    out = tmp_path / "output"                       # the notebooks' default out_dir, beside them
    for fig in ("fig1", "fig2", "fig3"):
        assert (out / "figures" / f"{fig}.png").stat().st_size > 10_000
    table2 = report.read_table(out / "tables" / "table2.csv")
    check_recomputed(table2, ["kt_1"])              # 03's default weighting, with the full budget
    assert table2.at["objective", "kt_1"] < paper.table(2).at["objective", "kt_1"]
    check_recomputed(report.read_table(out / "tables" / "table4.csv"), LABELS)
    assert "## Table 2: ALCPSO" in (out / "summary.md").read_text()
    assert "## Robustness over seeds" in (out / "summary.md").read_text()


# ---------------------------------------------------------------------------------------------
# one small-budget reproduction


def test_progress_one_line_per_notebook(small_run):
    _, lines = small_run
    runs = [line for line in lines if line.startswith("[")]
    assert len(runs) == len(NAMES) - 1 + len(LABELS)
    assert all(line.rstrip().endswith(" s") for line in runs)
    assert any("03_alcpso (K_T = 0.8)" in line for line in runs)


def test_executed_notebooks_and_html(small_run):
    out, _ = small_run
    expected = [n for n in NAMES if n != "03_alcpso"] + [f"03_alcpso_{label}" for label in LABELS]
    assert sorted(p.stem for p in (out / "notebooks").glob("*.ipynb")) == sorted(expected)
    for stem in expected:
        nb = nbformat.read(out / "notebooks" / f"{stem}.ipynb", as_version=4)
        assert not [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
        assert "<html" in (out / "notebooks" / f"{stem}.html").read_text()[:1000].lower()
    assert not list(out.glob(".staging-*")) and not (out / "failed").exists()


def test_figures(small_run):
    out, _ = small_run
    names = {p.name for p in (out / "figures").glob("*.png")}
    assert {f"fig{i}.png" for i in range(1, 6)} <= names
    assert {"alcpso_kt_0.8.png", "alcpso_kt_0.2.png", "summary_gaps.png", "robustness.png"} <= names
    assert {f"convergence_alcpso_{label}.png" for label in LABELS} <= names
    for name in names:
        assert (out / "figures" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_table1_ours_paper_difference(small_run):
    out, _ = small_run
    t = pd.read_csv(out / "tables" / "table1.csv", index_col=[0, 1])
    printed = paper.table(1)
    assert [int(c) for c in t.columns] == list(printed.columns)
    arm, path = PlanarArm.from_environment(ENV.robot), CirclePath.from_environment(ENV.path)
    ours = solve_ik(arm, ENV.robot.start_deg, path, ENV.ik, path.plan_times()).T
    for j in range(3):
        np.testing.assert_allclose(t.loc[(j + 1, "paper")].to_numpy(), printed.loc[j + 1].to_numpy())
        np.testing.assert_allclose(t.loc[(j + 1, "ours")].to_numpy(), ours[j], atol=1e-9)
        np.testing.assert_allclose(t.loc[(j + 1, "difference")].to_numpy(), ours[j] - printed.loc[j + 1].to_numpy(),
                                   atol=1e-9)
    assert t.xs("difference", level=1).abs().to_numpy().max() < 0.3


def test_initial_column(small_run):
    out, _ = small_run
    t = report.read_table(out / "tables" / "table2_initial.csv")
    assert t.at["sum_h", "ours"] == 60.0
    assert round(t.at["jerk_integral", "ours"], 4) == 0.1120 and t.at["jerk_integral", "paper"] == 0.1119


def test_table2_row_per_quantity_column_per_weighting(small_run):
    out, _ = small_run
    table2 = report.read_table(out / "tables" / "table2.csv")
    check_recomputed(table2, LABELS)
    for label in LABELS:                            # the same numbers as the run that 03 saved
        run = json.loads((out / "runs" / f"alcpso_{label}.json").read_text())
        np.testing.assert_array_equal(table2.loc[[f"h{i + 1}" for i in range(8)], label], run["h"])
        column = report.read_table(out / "tables" / f"table2_{label}.csv")
        np.testing.assert_array_equal(column[label].to_numpy(), table2[label].to_numpy())


def test_tables_3_4_and_best_known(small_run):
    out, _ = small_run
    check_recomputed(report.read_table(out / "tables" / "table3.csv"), LABELS)
    check_recomputed(report.read_table(out / "tables" / "table4.csv"), LABELS)
    check_recomputed(report.read_table(out / "tables" / "multistart.csv"), LABELS)
    best = report.read_table(out / "tables" / "best_known.csv")
    check_recomputed(best, LABELS)
    for name in ("table2", "table3", "table4", "multistart"):
        t = report.read_table(out / "tables" / f"{name}.csv")
        feasible = t.loc["feasible"] > 0
        assert (best.loc["objective"][feasible] <= t.loc["objective"][feasible] + 1e-12).all()


def test_summary_tables_and_markdown(small_run):
    out, _ = small_run
    s2 = pd.read_csv(out / "tables" / "summary_table2.csv", index_col=0)
    best = report.read_table(out / "tables" / "best_known.csv")
    ours = report.read_table(out / "tables" / "table2.csv")
    printed = paper.table(2)
    assert list(s2.index) == list(ENV.objective.k_t)
    for k in ENV.objective.k_t:
        label = report.kt_label(k)
        assert s2.at[k, "f paper"] == printed.at["objective", label]
        assert s2.at[k, "f ours"] == ours.at["objective", label]
        f_best = best.at["objective", label]
        np.testing.assert_allclose(s2.at[k, "gap ours %"], 100 * (ours.at["objective", label] - f_best) / f_best)
        np.testing.assert_allclose(s2.at[k, "gap paper %"], 100 * (printed.at["objective", label] - f_best) / f_best)
        assert s2.at[k, "time paper (s)"] == printed.at["time_s", label]
        # the paper's own h, evaluated by our problem, gives back (about) its printed f
        np.testing.assert_allclose(s2.at[k, "f at paper's h"], printed.at["objective", label], rtol=2e-3)
    s3 = pd.read_csv(out / "tables" / "summary_table3.csv", index_col=0)
    assert np.isnan(s3.at[0.8, "f paper"]) and s3.at[1.0, "f paper"] == paper.table(3).at["objective", "kt_1"]
    md = (out / "summary.md").read_text()
    from importlib import metadata

    for needle in ("- date: ", f"alcpso {metadata.version('alcpso')}", str(ENV.source), "## Table 2: ALCPSO",
                   "## Table 3", "## Table 4", "## Best-known optimum", "budget: overrides alcpso.k_max = 15"):
        assert needle in md, needle


def test_robustness_runs_and_summary(small_run):
    """07's runs recomputed from their h; the seed-default ALCPSO run is 03's; the summary counts them."""
    out, _ = small_run
    runs = study.unflat(pd.read_csv(out / "tables" / "robustness_runs.csv", index_col=0))
    assert list(runs.columns) == list(study.RECORD)
    assert len(runs) == 2 * len(LABELS) * 2 and set(runs["seed"]) == {ENV.seeds.default, ENV.seeds.default + 1}
    for r in runs.itertuples():
        e = problem(r.k_t).evaluate(np.array([r.h]))
        assert (r.objective, r.total_time, r.jerk_integral) == (e.objective[0], e.total_time[0], e.jerk_integral[0])
        assert r.feasible == (e.max_violation[0] <= 1e-4)
        if r.method == "alcpso" and r.seed == ENV.seeds.default:
            assert r.h == report.load_run(out / "runs" / f"alcpso_{report.kt_label(r.k_t)}.json")["h"]
    s = pd.read_csv(out / "tables" / "robustness.csv", index_col=[0, 1])
    best = report.read_table(out / "tables" / "best_known.csv")
    for (method, k), row in s.iterrows():
        g = runs[(runs["method"] == method) & (runs["k_t"] == k)]
        f = g.loc[g["feasible"], "objective"]
        assert (row["runs"], row["feasible"]) == (2, len(f))
        assert row["f best-known"] == best.at["objective", report.kt_label(k)]
        if len(f):
            assert row["f median"] == f.median()
    assert "## Robustness over seeds" in (out / "summary.md").read_text()


def test_controller_side_files(small_run):
    """10's table: our row is the recommended solve at K_T = 1 (the notebook's default method, whatever the
    budget: the paper's PSO at a quick budget lost to ruckig), ruckig's rows the closed chain of
    rest-to-rest motions, every row's ratios from its own samples; the 1 kHz file read back within limits."""
    pytest.importorskip("ruckig")
    pytest.importorskip("toppra")
    from alcpso.models.samples import check_samples, read_csv
    from alcpso.peers import controllers

    out, _ = small_run
    t = pd.read_csv(out / "tables" / "controller.csv", index_col=0)
    ours = "ours (recommended, K_T = 1)"
    assert list(t.index) == [ours, "ruckig", "ruckig, phase sync", "toppra", "toppra, const. accel"]
    run = solve(TimeJerkProblem.from_environment(ENV, k_t=1.0), "recommended", ENV).record()
    assert t.at[ours, "total time (s)"] == run["total_time"]
    W = TimeJerkProblem.from_environment(ENV).waypoints
    np.testing.assert_allclose(t.at["ruckig", "total time (s)"],
                               controllers.ruckig_trajectory(W, ENV.limits).duration, rtol=1e-12)
    assert t.loc["ruckig", [f"peak jerk q{j + 1} (deg/s^3)" for j in range(2)]].tolist() == pytest.approx([5.0, 5.0])
    assert t.loc[["ruckig", "ruckig, phase sync"], ["max v/limit", "max a/limit", "max jerk/limit"]].max().max() \
        < 1 + 1e-9
    assert t.at["toppra", "total time (s)"] < t.at[ours, "total time (s)"] < t.at["ruckig", "total time (s)"]
    assert (t["deviation max (mm)"] > 0).all()
    times, samples = read_csv(out / "runs" / "controller_kt_1.csv")
    assert times[-1] == pytest.approx(run["total_time"]) and np.diff(times)[:-1] == pytest.approx(1e-3)
    assert check_samples(times, samples, ENV.limits).worst_ratio < 1 + 1e-4
    assert {"controller.png", "controller_tip.png"} <= {p.name for p in (out / "figures").glob("*.png")}


def test_pareto_side_files(small_run):
    """11_pareto's fronts recomputed from their h; non-dominated, sorted; the quality tables and figures."""
    from alcpso import pareto

    out, _ = small_run
    for task in ("paper", "five_joint"):
        df = pareto.read_front(out / "tables" / f"pareto_front_{task}.csv")
        assert list(df.columns) == list(pareto.COLUMNS) and df["feasible"].all()
        assert (np.diff(df["total_time"]) > 0).all() and (np.diff(df["jerk_integral"]) < 0).all()
        if task == "paper":
            for r in df.itertuples():
                p = pareto.limited(problem(0.0), r.tau, r.k_t)
                e = p.evaluate(np.array([r.h]))
                assert (e.total_time[0], e.jerk_integral[0]) == (r.total_time, r.jerk_integral)
                assert e.max_violation[0] <= 1e-4
        q = pd.read_csv(out / "tables" / f"pareto_quality_{task}.csv", index_col=0)
        assert {"ours", "NSGA-II 1x"} <= set(q.index)
        for name in (f"pareto_front_{task}.png", f"pareto_trajectories_{task}.png"):
            assert (out / "figures" / name).stat().st_size > 10_000


def test_recordings(small_run):
    out, _ = small_run
    names = sorted(p.name for p in (out / "recordings").glob("*.rrd"))
    assert names == sorted(["initial.rrd"] + [f"alcpso_{label}.rrd" for label in LABELS])
    assert all((out / "recordings" / n).stat().st_size > 1000 for n in names)


def test_partial_run_into_a_fresh_folder_summarises_what_is_there(tmp_path, monkeypatch):
    """--only one weighting of 03 into an empty folder: 06 shows Table 2 for it and names what is missing."""
    monkeypatch.setitem(reproduce.BUDGETS, "quick", SMALL)
    out = tmp_path / "reports"
    reproduce.run(out, only="03_alcpso_kt_0.5", budget="quick", log=lambda line: None)
    s2 = pd.read_csv(out / "tables" / "summary_table2.csv", index_col=0)
    assert list(s2.index) == [0.5]
    assert not (out / "tables" / "summary_table3.csv").exists()
    md = (out / "summary.md").read_text()
    assert "## Table 2: ALCPSO" in md and "## Table 3" not in md
    nb = nbformat.read(out / "notebooks" / "06_summary.ipynb", as_version=4)
    shown = "".join(o.get("data", {}).get("text/plain", "") for c in nb.cells if c.cell_type == "code"
                    for o in c.outputs)
    assert "summary_table3: no runs here; run 04_interior_penalty" in shown


# ---------------------------------------------------------------------------------------------
# failures


def test_failing_notebook_exits_nonzero_and_keeps_earlier_reports(tmp_path, monkeypatch, capsys):
    out = tmp_path / "reports"
    reproduce.run(out, only="01", log=lambda line: None)        # an earlier report
    (out / "README.md").write_text("kept\n")
    before = snapshot(out)
    monkeypatch.setitem(reproduce.BUDGETS, "quick", {"alcpso": {"k_max": 0}})   # 03 and 06 raise on reading it
    code = cli.main(["reproduce", "--out", str(out), "--only", "03_alcpso_kt_1", "--budget", "quick"])
    said = [line for line in capsys.readouterr().err.splitlines() if line.startswith("alcpso: reproduce:")]
    assert code == 1
    assert len(said) == 3, said                     # each failure in one line (06 ran after 03 failed), the count
    assert "03_alcpso_kt_1" in said[0] and "cell [" in said[0] and "InputError" in said[0] and "k_max" in said[0]
    assert "06_summary" in said[1] and "2 of 2 notebooks failed" in said[2]
    assert snapshot(out) == before                                 # earlier reports untouched
    for i, stem in enumerate(("03_alcpso_kt_1", "06_summary")):
        kept = out / "failed" / "notebooks" / f"{stem}.ipynb"
        assert str(kept) in said[i]
        nb = nbformat.read(kept, as_version=4)
        assert any(o.output_type == "error" for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert not list(out.glob(".staging-*"))


@pytest.mark.parametrize("argv, needle", [
    (["--only", "nope"], "--only 'nope' matches no notebook"),
    (["--budget", "huge"], "--budget"),
    (["--env", "/nonexistent/env.toml"], "environment file not found"),
])
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, argv, needle):
    code = cli.main(["reproduce", "--out", str(tmp_path / "r"), *argv])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and needle in err
    assert not (tmp_path / "r").exists() or not any((tmp_path / "r").iterdir())


def test_import_stays_light():
    code = ("import sys, alcpso.report, alcpso.reproduce; "
            "print(sorted(m for m in ('pandas', 'matplotlib', 'papermill', 'rerun', 'nbconvert') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_benchmark_suite_runs_best_known_and_success(small_run):
    """08 at its tiny size: every run's numbers follow from its h on its own task; the best-known f is
    at or below every feasible run; the success table counts what it says; the figures exist."""
    from alcpso.report import suite
    from alcpso.task import problems

    out, _ = small_run
    runs = pd.read_csv(out / "tables" / "suite_runs.csv", index_col=0, keep_default_na=False,
                       na_values={"objective": [""], "nfev": [""], "nit": [""]})
    assert tuple(runs.columns[:len(study.COLUMNS)]) == study.COLUMNS and "trace" in runs.columns
    assert set(runs["problem"]) == set(suite.SIZES["tiny"]["tasks"]) and (runs["error"] == "").all()
    assert {"alcpso", "sqp", "multistart", "penalty", "de"} <= set(runs["method"])
    for r in runs.itertuples():
        e = TimeJerkProblem.from_environment(problems.task(r.problem), k_t=r.k_t).evaluate(np.array([json.loads(r.h)]))
        assert (r.objective, r.max_violation) == (e.objective[0], e.max_violation[0])
        assert r.feasible == (e.max_violation[0] <= 1e-4)
        trace = np.array(json.loads(r.trace))
        assert trace[-1, 0] == r.nfev and np.all(np.diff(trace[:, 0]) >= 0) and np.all(np.diff(trace[:, 2]) <= 0)
    best = pd.read_csv(out / "tables" / "suite_best_known.csv", index_col=[0, 1])
    for (p, k), g in runs[runs["feasible"]].groupby(["problem", "k_t"]):
        assert best.at[(p, k), "f"] <= g["objective"].min()
    s = pd.read_csv(out / "tables" / "suite_success_by_task.csv", index_col=0)
    for p in best.index.get_level_values(0).unique():
        ok = runs[(runs["problem"] == p) & (runs["method"] == "sqp")]
        f = best.loc[p, "f"].to_numpy()
        assert s.at["SQP (uniform start)", p] == float(np.mean(ok["feasible"] & (ok["objective"] <= f * (1 + 1e-3))))
    for name in ("suite_ecdf.png", "suite_profiles.png"):
        assert (out / "figures" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_path_accuracy_tables_and_figures(small_run):
    """09: one row per plan-point count for the paper's circle and the spatial task; the worst deviation
    at the fewest points is the one `alcpso.task.accuracy` gives for the same count, recomputed here."""
    from alcpso.solvers import solve
    from alcpso.task import accuracy

    out, _ = small_run
    for name in ("paper_circle", "puma560_circle"):
        t = pd.read_csv(out / "tables" / f"path_accuracy_{name}.csv", index_col=0)
        assert list(t.index) == [7, 13, 25, 49] and t["feasible"].all()
        assert (t["rms deviation [mm]"] <= t["max deviation [mm]"]).all()
        assert t["max deviation [mm]"].iloc[-1] < t["max deviation [mm]"].iloc[0]
        assert (out / "figures" / f"path_accuracy_{name}.png").read_bytes()[:4] == b"\x89PNG"
    paper_t = pd.read_csv(out / "tables" / "path_accuracy_paper_circle.csv", index_col=0)
    assert 30.0 < paper_t.at[7, "max deviation [mm]"] < 60.0       # the 47 mm
    env = load(None, {"sqp": SMALL["sqp"]})
    task = env.with_plan_points(7)
    problem = TimeJerkProblem.from_environment(task, k_t=1.0)
    result = solve(problem, "sqp", task, seed=env.seeds.default)
    d = accuracy.from_environment(task, problem.trajectory(result.h))
    assert paper_t.at[7, "max deviation [mm]"] == pytest.approx(d.max_mm, rel=1e-9)
    assert paper_t.at[7, "total time [s]"] == pytest.approx(result.total_time, rel=1e-12)
    assert (out / "figures" / "path_accuracy.png").is_file()
