"""The notebook suite on tasks that are not the paper's: the README's example arm and a task file of each
kind in data/ (KINDS). Each notebook's code runs as `alcpso reproduce` would run it (the same plan, the same
parameters, a small budget), but in this process, so that a dozen tasks cost seconds, not a kernel
start per notebook; tests/test_notebooks.py runs the same notebooks through papermill. What does not
apply to a task is a printed line, never an exception, and the paper's columns appear only for the
paper's task."""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import pandas as pd
import pytest

from alcpso import load, reproduce
from alcpso.base import resources
from alcpso.task import paper

pytestmark = pytest.mark.slow  # the notebooks on tasks other than the paper's

README = Path(__file__).resolve().parents[1] / "README.md"
SMALL = {"alcpso": {"k_max": 10, "nu_max": 3}, "penalty": {"k_max": 10, "nu_max": 3}, "sqp": {"starts": 2},
         "seeds": {"robustness": 2}}
# Smaller sweeps than reproduce's, so that a dozen tasks stay within seconds each; 08 runs the suite's own
# tasks whatever the environment (tests/test_notebooks.py runs it), so it is left out here.
PARAMETERS = {"09_path_accuracy": {"plan_points": [5, 9], "spatial_task": None}, "10_controller": {"grid": 100},
              "11_pareto": {"points": 3, "best_points": 0, "nsga_factors": []},
              # the task's own path only (test_notebooks runs the notebook's own tasks), adaptively, at 2 mm
              "13_tolerance": {"tasks": [], "placements": ["adaptive"], "tolerances": [2.0]}}
# 12 solves growing random tasks and the environment's path at many sizes: a benchmark, not a per-task check.
NOT_PER_TASK = {"08_benchmark_suite", "14_scaling"}


def readme_example(tmp_path: Path) -> Path:
    """The README's "environment for another arm", exactly as printed there."""
    text = README.read_text(encoding="utf-8")
    block = re.search(r"An environment for another arm.*?```toml\n(.*?)```", text, re.S)
    assert block, "README.md lost its example environment"
    f = tmp_path / "my_arm.toml"
    f.write_text(block.group(1))
    return f


# One task file of each kind runs every notebook; the others are the same kind at another size or with
# other numbers (test_problems reads every file, test_recommended solves every one).
KINDS = {
    "paper": "the paper's task, from a file",
    "circle_13": "the paper's arm on its circle, not the paper's plan points (circle_25, circle_49 alike)",
    "planar4_line": "a 4-joint planar arm on a line",
    "puma560_circle": "a DH arm on a circle in space",
    "ur5_polyline": "a URDF arm on a blended polyline",
    "ur5_torque": "a URDF arm with inertias, torque limits and a payload (12_dynamics runs)",
    "random_6x10": "a joint-space table, 6 joints, no robot (random_6x25, five_joint alike)",
    "zhao2022_6x6": "a published joint-space table (yu2025_6x4 alike)",
}


def environments_in_data() -> list:
    """The task files of KINDS, and any other environment file in data/ outside the suite's problems/.
    The dense tasks (problems.DENSE, hundreds of intervals) and the Panda (problems.ROBOTS) are
    benchmarks: 14_scaling, benchmarks/scaling.py and benchmarks/robot_tasks.py run them."""
    out = []
    for p in sorted(p for p in resources.data().rglob("*.toml") if "[limits]" in p.read_text(encoding="utf-8")):
        if p.parent.name == "problems" and p.stem not in KINDS:
            continue
        out.append(p)
    missing = set(KINDS) - {p.stem for p in out}
    assert not missing, f"KINDS names task files that data/problems/ lacks: {sorted(missing)}"
    return out


def run_suite(env_file: Path, out: Path) -> dict[str, str]:
    """Every notebook of the plan, its code cells executed in order; {notebook output: printed text}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    printed = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(reproduce.BUDGETS, "quick", SMALL)
        jobs = reproduce.plan(env_file, budget="quick")
    for job in (j for j in jobs if j.notebook not in NOT_PER_TASK):
        nb = json.loads((resources.notebooks() / f"{job.notebook}.ipynb").read_text(encoding="utf-8"))
        ns: dict = {"display": lambda *a, **k: None, "__name__": "__main__"}
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            for i, cell in enumerate(c for c in nb["cells"] if c["cell_type"] == "code"):
                exec(compile("".join(cell["source"]), f"{job.output}[{i}]", "exec"), ns)
                if "parameters" in cell["metadata"].get("tags", []):
                    ns.update(job.parameters, out_dir=str(out), workers=1, **PARAMETERS.get(job.notebook, {}))
                    if job.notebook == "11_pareto":
                        ns["other_env"] = str(env_file)          # the task's own front only
        plt.close("all")
        printed[job.output] = buf.getvalue()
    return printed


def check_not_the_paper(out: Path, printed: dict[str, str]) -> None:
    for name in ("summary_table2", "summary_table3", "summary_table4"):
        df = pd.read_csv(out / "tables" / f"{name}.csv", index_col=0)
        assert not [c for c in df.columns if "paper" in c], (name, list(df.columns))
    assert "not the paper's task" in printed["06_summary"]
    md = (out / "summary.md").read_text(encoding="utf-8")
    assert "reproduction of Lu et al." not in md and "## Table 2" in md


def test_the_readme_example_arm_runs_every_notebook(tmp_path):
    env_file = readme_example(tmp_path)
    out = tmp_path / "out"
    printed = run_suite(env_file, out)
    assert "no [robot] and [path]" in printed["01_inverse_kinematics"]
    assert not (out / "figures" / "fig1.png").exists() and not (out / "tables" / "table1.csv").exists()
    assert (out / "figures" / "fig2.png").is_file() and (out / "tables" / "robustness.csv").is_file()
    check_not_the_paper(out, printed)
    assert not paper.is_papers_task(load(env_file))


@pytest.mark.parametrize("env_file", environments_in_data(), ids=lambda p: str(p.relative_to(resources.data())))
def test_each_kind_of_task_runs_every_notebook(tmp_path, env_file):
    out = tmp_path / "out"
    printed = run_suite(env_file, out)
    if not paper.is_papers_task(load(env_file)):
        check_not_the_paper(out, printed)
    assert (out / "summary.md").is_file()


def test_the_paper_is_recognised_from_its_table_and_from_its_ik():
    env = load()
    assert paper.is_papers_task(env)
    from dataclasses import replace

    assert paper.is_papers_task(env.with_changes(waypoints=replace(env.waypoints, source="ik", joints_deg=None)))
    assert not paper.is_papers_task(env.with_changes(limits=replace(env.limits, total_time_s=50.0)))
    assert not paper.is_papers_task(env.with_changes(objective=replace(env.objective, alpha=10.0)))
    moved = [list(r) for r in env.waypoints.joints_deg]
    moved[0][3] += 1.0
    assert not paper.is_papers_task(env.with_changes(waypoints=replace(env.waypoints, joints_deg=moved)))
