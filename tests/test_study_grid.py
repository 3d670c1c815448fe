"""``alcpso study``: one grid gives one table on the builtin map, a LocalCluster and a Dask scheduler
with a worker started here as separate processes; a killed study keeps its rows and ``--resume`` runs
only the rest; a run that raises is a row with its error; bad input is one line and exit 2, and an
earlier table survives it. Budgets are small to stay fast."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from alcpso import cli, study
from alcpso.cli import study as cli_study
from alcpso.task.environment import load
from alcpso.task.problem import TimeJerkProblem

distributed = pytest.importorskip("distributed")

TASK = """
[waypoints]
source = "table"
joints_deg = [
    [30.00, 39.94, 49.24, 47.66, 37.60, 29.48, 30.04],
    [-49.03, -57.25, -72.45, -79.89, -72.42, -57.16, -49.14],
    [-38.27, -42.00, -49.16, -52.48, -49.25, -42.30, -37.96],
]
[limits]
velocity_deg_s = {v}
acceleration_deg_s2 = 3.0
jerk_deg_s3 = 5.0
total_time_s = 60.0
[objective]
alpha = 100.0
k_t = [1.0]
[alcpso]
k_max = 15
nu_max = 4
[sqp]
starts = {starts}
"""


def write_task(folder: Path, name: str, velocity: float = 3.0, starts: int = 3) -> str:
    path = folder / f"{name}.toml"
    path.write_text(TASK.format(v=velocity, starts=starts))
    return str(path)


@pytest.fixture(scope="module")
def tasks(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tasks")
    return [write_task(folder, "paper"), write_task(folder, "loose", velocity=4.0)]


def quiet(line: str) -> None:
    pass


def snapshot(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """A Dask scheduler and one single-threaded worker, each its own process, on 127.0.0.1."""
    folder = tmp_path_factory.mktemp("cluster")
    address = f"tcp://127.0.0.1:{free_port()}"
    common = dict(cwd=folder, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port",
                               address.rsplit(":", 1)[1], "--no-dashboard"], **common)]
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--nthreads", "1",
                                       "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1",
                                       "--death-timeout", "60"], **common))
        deadline = time.monotonic() + 60
        while True:                                   # the scheduler takes a moment to listen
            try:
                with distributed.Client(address, timeout=5) as client:
                    client.wait_for_workers(1, timeout=60)
                break
            except OSError:
                if time.monotonic() > deadline or procs[0].poll() is not None:
                    raise
                time.sleep(0.5)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


GRID = dict(methods=["alcpso", "sqp"], k_ts=[1.0, 0.5], seeds=2)


def envs(paths):
    return {Path(p).stem: load(p) for p in paths}


@pytest.mark.slow
def test_the_same_table_on_the_builtin_map_a_local_cluster_and_a_remote_scheduler(tasks, scheduler, tmp_path):
    tables = {}
    for name, where in (("builtin", None), ("local", "local"), ("remote", scheduler)):
        returned = study.study(envs(tasks), **GRID, out=tmp_path / name, scheduler=where, workers=2,
                               progress=quiet)
        written = study.read(tmp_path / name)
        pd.testing.assert_frame_equal(returned, written)
        csv = pd.read_csv(tmp_path / name / "runs.csv", keep_default_na=False)
        assert tuple(csv.columns) == study.COLUMNS and len(csv) == len(written)
        np.testing.assert_array_equal(csv["objective"].to_numpy(float), written["objective"].to_numpy())
        assert list(csv["h"]) == list(written["h"]) and set(csv["error"]) == {""}
        tables[name] = written.drop(columns="wall_s")
    pd.testing.assert_frame_equal(tables["builtin"], tables["local"])
    pd.testing.assert_frame_equal(tables["builtin"], tables["remote"])
    t = tables["builtin"]
    assert tuple(study.read(tmp_path / "builtin").columns) == study.COLUMNS
    assert len(t) == 2 * 2 * 2 * 2 and list(t["problem"].unique()) == ["paper", "loose"]
    assert list(t["seed"][:2]) == [2017, 2018] and set(t["alpha"]) == {100.0}
    for r in t.itertuples():                          # every row is its own h, judged by the problem
        p = TimeJerkProblem.from_environment(load(tasks[r.problem == "loose"]), k_t=r.k_t, alpha=r.alpha)
        e = p.evaluate(np.array([json.loads(r.h)]))
        assert (r.objective, r.max_violation) == (e.objective[0], e.max_violation[0])
        assert r.feasible == (e.max_violation[0] <= 1e-4) and r.nfev > 0 and r.nit > 0


def run_cli(*argv: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "alcpso", "study", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


@pytest.mark.slow
def test_a_killed_study_keeps_its_rows_and_resume_runs_only_the_rest(tmp_path, scheduler):
    task = write_task(tmp_path, "slow", starts=20)    # multi-start runs, slow enough to be caught halfway
    out = tmp_path / "study"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    argv = ["--env", task, "--methods", "multistart", "--kt", "1,0", "--seeds", "4", "--out", str(out),
            "--scheduler", scheduler]
    p = run_cli(*argv, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and p.poll() is None:
            if (out / "runs.parquet").exists() and len(study.read(out)) >= 2:
                break
            time.sleep(0.02)
    finally:
        os.killpg(p.pid, signal.SIGKILL)               # the study's own process group, started above
        p.communicate()
    kept = study.read(out)
    assert 2 <= len(kept) < 8, "the study should be halfway when it is killed"
    assert (out / "notes.txt").read_text() == "mine\n"
    again = run_cli(*argv, "--resume")
    _, err = again.communicate(timeout=120)
    assert again.returncode == 0, err
    assert f"study: {8 - len(kept)} run" in err and "on the Dask cluster" in err and f"({len(kept)} already in" in err
    assert sum(line.startswith("study [") for line in err.splitlines()) == 8 - len(kept)
    full = study.read(out)
    assert len(full) == 8 and set(full["error"]) == {""}
    merged = full.merge(kept, on=list(study.KEY), suffixes=("", "_kept"))
    assert len(merged) == len(kept) and (merged["wall_s"] == merged["wall_s_kept"]).all()   # not run again
    assert (out / "notes.txt").read_text() == "mine\n"
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "runs.csv", "runs.parquet"]


def test_a_raising_run_is_a_row_with_its_error_and_resume_runs_it_again(tasks, tmp_path, monkeypatch, capsys):
    import alcpso.solvers

    solve = alcpso.solvers.solve

    def flaky(problem, method, env, seed=None):
        if seed == 2018 and method == "sqp":
            raise FloatingPointError("singular\nmatrix")
        return solve(problem, method, env, seed=seed)

    monkeypatch.setattr(alcpso.solvers, "solve", flaky)
    code = cli_study.command(tasks[:1], "alcpso,sqp", "1", 2, str(tmp_path), scheduler=None)
    assert code == 1 and "1 raised" in capsys.readouterr().err
    t = study.read(tmp_path)
    bad = t[t["error"] != ""]
    assert len(t) == 4 and list(bad["seed"]) == [2018] and list(bad["method"]) == ["sqp"]
    assert bad["error"].iloc[0] == "FloatingPointError: singular matrix"
    assert bad["objective"].isna().all() and not bad["feasible"].any() and bad["nfev"].isna().all()
    assert t.loc[t["error"] == "", "feasible"].all()
    monkeypatch.setattr(alcpso.solvers, "solve", solve)
    assert cli_study.command(tasks[:1], "alcpso,sqp", "1", 2, str(tmp_path), scheduler=None, resume=True) == 0
    err = capsys.readouterr().err
    assert "study: 1 run on this process (3 already in" in err
    fixed = study.read(tmp_path)
    assert set(fixed["error"]) == {""}
    pd.testing.assert_frame_equal(fixed[fixed["seed"] == 2017], t[t["seed"] == 2017])


@pytest.fixture
def earlier(tasks, tmp_path):
    """A folder with an earlier study's table and a file of the user's."""
    out = tmp_path / "earlier"
    study.study(envs(tasks[:1]), ["sqp"], [1.0], 1, out=out, progress=quiet)
    (out / "notes.txt").write_text("mine\n")
    return out


@pytest.mark.parametrize("change, needle", [
    ({"--env": "/nonexistent/task.toml"}, "environment file not found: /nonexistent/task.toml"),
    ({"--methods": "sqp,nope"}, "--methods: unknown method 'nope'"),
    ({"--kt": "1,1.5"}, "--kt must lie in [0, 1]"),
    ({"--kt": "-0.1"}, "--kt must lie in [0, 1]"),
    ({"--seeds": "0"}, "--seeds must be at least 1"),
    ({"--alpha": "-1"}, "--alpha must be a finite number >= 0"),
    ({"--scheduler": "nowhere"}, "--scheduler must be 'local' or an address"),
    ({"--scheduler": "UNREACHABLE"}, "no Dask scheduler answered within 2 s"),
    ({"--resume": None}, None),                                    # the one that is not an error
])
def test_bad_input_is_one_line_exit_2_and_the_earlier_table_stays(tasks, earlier, capsys, monkeypatch,
                                                                  change, needle):
    monkeypatch.setattr(study.executors, "CONNECT_TIMEOUT_S", 2.0)
    args = {"--env": tasks[0], "--methods": "sqp", "--kt": "1", "--seeds": "1", "--out": str(earlier),
            "--scheduler": "local", **change}
    if args["--scheduler"] == "UNREACHABLE":
        args["--scheduler"] = f"tcp://127.0.0.1:{free_port()}"          # nothing listens there
    if needle is not None:                        # even with --resume and a run to do, nothing runs or is written
        args = {**args, "--kt": change.get("--kt", "0.5"), "--resume": None}
    argv = [x for k, v in args.items() for x in ((k,) if v is None else (k, v))]
    before = snapshot(earlier)
    if needle is None:                            # the same grid, resumed: nothing to run, nothing rewritten
        assert cli.main(["study", *argv]) == 0
        assert "study: 0 runs" in capsys.readouterr().err and snapshot(earlier) == before
        return
    assert cli.main(["study", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("alcpso: error: ") and needle in err, err
    assert snapshot(earlier) == before


def test_out_must_be_a_folder_and_a_table_is_not_overwritten_without_resume(tasks, earlier, tmp_path, capsys):
    base = ["study", "--env", tasks[0], "--methods", "sqp", "--kt", "1", "--seeds", "1", "--scheduler", "local"]
    before = snapshot(earlier)
    assert cli.main([*base, "--out", str(earlier / "notes.txt")]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err
    assert cli.main([*base, "--out", str(earlier)]) == 2              # without --resume
    assert "already holds a study table (runs.parquet): pass --resume" in capsys.readouterr().err
    assert snapshot(earlier) == before
    theirs = tmp_path / "theirs"                   # a runs.csv the study did not write
    theirs.mkdir()
    (theirs / "runs.csv").write_text("a,b\n1,2\n")
    for extra in ([], ["--resume"]):
        assert cli.main([*base, "--out", str(theirs), *extra]) == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert (theirs / "runs.csv").read_text() == "a,b\n1,2\n"
    (theirs / "runs.csv").unlink()
    (theirs / "runs.parquet").write_text("not parquet")
    assert cli.main([*base, "--out", str(theirs), "--resume"]) == 2
    assert "is not a readable study table" in capsys.readouterr().err
    assert (theirs / "runs.parquet").read_text() == "not parquet"


def test_two_files_with_one_stem_and_the_grid_order(tasks, tmp_path, capsys):
    other = tmp_path / "x"
    other.mkdir()
    twin = write_task(other, "paper")
    assert cli.main(["study", "--env", tasks[0], "--env", twin, "--methods", "sqp", "--kt", "1", "--seeds", "1",
                     "--out", str(tmp_path / "o")]) == 2
    assert "the stem 'paper' too" in capsys.readouterr().err
    jobs = study.grid(envs(tasks), ["sqp", "alcpso"], [0.5, 1.0], [7, 3], alpha=50.0)
    assert [j.key for j in jobs[:4]] == [("paper", "sqp", 0.5, 50.0, 7), ("paper", "sqp", 0.5, 50.0, 3),
                                         ("paper", "sqp", 1.0, 50.0, 7), ("paper", "sqp", 1.0, 50.0, 3)]
    assert len(jobs) == 16 and jobs[-1].key == ("loose", "alcpso", 1.0, 50.0, 3)


@pytest.mark.parametrize("axis", [["--methods", "sqp,sqp", "--kt", "1"], ["--methods", "sqp", "--kt", "1,1.0"]])
def test_a_repeated_method_or_weighting_is_refused_before_any_run(tasks, tmp_path, capsys, axis):
    """A repeat ran its runs twice and kept one row: one line naming the flag instead, nothing written."""
    out = tmp_path / "o"
    assert cli.main(["study", "--env", tasks[0], *axis, "--seeds", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "twice" in err and axis[0 if "sqp,sqp" in axis else 2] in err
    assert not out.exists()
    with pytest.raises(Exception, match="seeds gives 7 twice"):
        study.grid(envs(tasks), ["sqp"], [1.0], [7, 7])


def test_import_stays_light():
    code = ("import sys, alcpso.study, alcpso.cli; "
            "print([m for m in ('dask', 'distributed', 'pyarrow', 'pandas') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
