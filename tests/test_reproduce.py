"""`alcpso reproduce` owns only what it writes: a user's files in --out survive, a file in the way
stops the run before anything moves, the sources are never an output folder, and a signal leaves no
staging folder behind. Each run here is one cheap notebook (01)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from alcpso import cli, reproduce
from alcpso.base import resources


def run_01(out: Path) -> None:
    reproduce.run(out, only="01", log=lambda line: None)


@pytest.mark.slow
def test_a_users_files_in_out_survive_a_run_and_a_rerun(tmp_path):
    out = tmp_path / "reports"
    (out / "notebooks").mkdir(parents=True)
    (out / "figures").mkdir()
    mine = {out / "notebooks" / "my_analysis.ipynb": b"{}", out / "figures" / "thesis.png": b"png",
            out / "README.md": b"notes\n", out / "tables" / "extra" / "keep.csv": b"a,b\n"}
    for path, data in mine.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    run_01(out)
    assert (out / "figures" / "fig1.png").is_file() and (out / "notebooks" / "01_inverse_kinematics.ipynb").is_file()
    run_01(out)                                   # the second run replaces its own files only
    for path, data in mine.items():
        assert path.read_bytes() == data
    listed = set(reproduce.staging._read_manifest(out)["files"])
    assert "figures/fig1.png" in listed and "figures/thesis.png" not in listed
    assert not list(out.glob(".staging-*")) and not list(out.glob(".old-*"))


def test_a_file_in_the_way_stops_the_run_before_anything_moves(tmp_path, capsys):
    out = tmp_path / "reports"
    (out / "notebooks").mkdir(parents=True)
    theirs = out / "notebooks" / "01_inverse_kinematics.ipynb"
    theirs.write_text("a user's own notebook\n")
    code = cli.main(["reproduce", "--out", str(out), "--only", "01"])
    err = capsys.readouterr().err
    assert code == 2 and "not a file that alcpso reproduce wrote" in err and len(err.strip().splitlines()) == 1
    assert theirs.read_text() == "a user's own notebook\n"


@pytest.mark.slow
def test_a_symlink_where_a_figure_goes_is_left_alone(tmp_path, capsys):
    out = tmp_path / "reports"
    run_01(out)
    elsewhere = tmp_path / "precious.png"
    elsewhere.write_bytes(b"precious")
    fig = out / "figures" / "fig1.png"
    fig.unlink()
    fig.symlink_to(elsewhere)
    code = cli.main(["reproduce", "--out", str(out), "--only", "01"])
    assert code == 2 and "figures/fig1.png" in capsys.readouterr().err
    assert fig.is_symlink() and elsewhere.read_bytes() == b"precious"


@pytest.mark.parametrize("where", ["root", "notebooks", "package", "data"])
def test_the_sources_are_never_an_output_folder(where, capsys):
    folder = {"root": resources.notebooks().resolve().parent, "notebooks": resources.notebooks(),
              "package": resources.path(), "data": resources.data("paper")}[where]
    before = sorted(os.listdir(folder))
    code = cli.main(["reproduce", "--out", str(folder), "--only", "01"])
    err = capsys.readouterr().err
    assert code == 2 and "choose" in err and len(err.strip().splitlines()) == 1
    assert sorted(os.listdir(folder)) == before


@pytest.mark.parametrize("out, needle", [
    ("file.txt", "exists and is not a folder"),
    ("file.txt/sub", "file.txt is not a folder"),
    ("", "the output folder is empty"),
])
def test_bad_out_is_one_line_exit_2(tmp_path, capsys, out, needle):
    (tmp_path / "file.txt").write_text("x")
    code = cli.main(["reproduce", "--out", str(tmp_path / out) if out else "", "--only", "01"])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1
    assert (tmp_path / "file.txt").read_text() == "x"


def test_a_read_only_out_is_refused(tmp_path, capsys):
    if os.geteuid() == 0:                 # root writes anywhere; a read-only file system is what stops it
        pytest.skip("as root, permission bits do not stop a write")
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o500)
    try:
        assert cli.main(["reproduce", "--out", str(out), "--only", "01"]) == 2
        assert "cannot write" in capsys.readouterr().err
    finally:
        out.chmod(0o700)


@pytest.mark.slow
def test_sigterm_removes_the_staging_folder_and_the_next_run_removes_a_killed_ones(tmp_path):
    out = tmp_path / "reports"
    out.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "alcpso", "reproduce", "--out", str(out), "--only", "01"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not list(out.glob(".staging-*")) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert list(out.glob(".staging-*")), "the run never started"
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "Traceback" not in err and "stopped by a signal" in err
    assert not list(out.glob(".staging-*"))
    stale = out / ".staging-killed"            # what SIGKILL leaves: a pid that no longer runs
    stale.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    (stale / reproduce.staging.PID).write_text(dead)
    run_01(out)
    assert not stale.exists()


def _fake_batch(monkeypatch, fail: str | None, calls: list):
    """papermill and nbconvert replaced: each notebook writes tables/<its output>.csv; ``fail`` raises
    after replacing 01's tables/shared.csv and writing a file of its own."""
    from alcpso.base.errors import NotebookFailed

    def execute(source, target, parameters, cwd):
        staging, name = Path(parameters["out_dir"]), target.stem
        calls.append(name)
        (staging / "tables").mkdir(exist_ok=True)
        target.write_text("{}")
        if name == fail:
            (staging / "tables" / "shared.csv").write_text("broken\n")
            (staging / "tables" / f"{name}.csv").write_text("partial\n")
            raise NotebookFailed(f"notebook {name} failed in cell [1] ('x = 1'): ValueError: boom")
        if name == "01_inverse_kinematics":
            (staging / "tables" / "shared.csv").write_text("from 01\n")
        (staging / "tables" / f"{name}.csv").write_text(f"{'again' if fail else 'first'}\n")

    monkeypatch.setattr(reproduce, "_execute", execute)
    monkeypatch.setattr(reproduce, "_html", lambda nb: nb.with_suffix(".html").write_text("<html></html>"))


def test_a_failing_notebook_stops_no_other_and_loses_no_earlier_report(tmp_path, monkeypatch):
    from alcpso.base.errors import NotebookFailed

    out, first, again = tmp_path / "out", [], []
    _fake_batch(monkeypatch, None, first)
    reproduce.run(out, budget="quick", log=lambda line: None)             # an earlier, complete run
    _fake_batch(monkeypatch, "02_initial_trajectory", again)
    with pytest.raises(NotebookFailed) as e:
        reproduce.run(out, budget="quick", log=lambda line: None)
    lines = str(e.value).splitlines()
    assert again == first and len(first) > 3                             # every notebook ran, in order
    assert len(lines) == 2 and "02_initial_trajectory failed in cell [1]" in lines[0]
    assert str(out / "failed" / "notebooks" / "02_initial_trajectory.ipynb") in lines[0]
    assert lines[1].startswith(f"1 of {len(first)} notebooks failed")
    assert (out / "tables" / "shared.csv").read_text() == "from 01\n"      # what the failed one replaced: back
    assert (out / "tables" / "02_initial_trajectory.csv").read_text() == "first\n"   # its earlier report stays
    assert (out / "failed" / "tables" / "02_initial_trajectory.csv").read_text() == "partial\n"
    for name in first[2:]:                                                # the later ones: this run's
        assert (out / "tables" / f"{name}.csv").read_text() == "again\n", name
    assert not list(out.glob(".staging-*"))
    _fake_batch(monkeypatch, None, [])
    reproduce.run(out, budget="quick", log=lambda line: None)             # a clean run clears failed/
    assert not (out / "failed").exists() and (out / "tables" / "02_initial_trajectory.csv").read_text() == "first\n"
