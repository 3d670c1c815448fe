"""Every bad input a hostile user tried, by category: one line on stderr naming the argument or key,
exit 2, no traceback, nothing written and nothing earlier destroyed. Outputs go where the user meant:
through symlinks and hard links, keeping a file's mode, and to standard output for '-'."""

from __future__ import annotations

import json
import math
import os
import stat

import numpy as np
import pytest

import alcpso
import alcpso.task.ik
from alcpso import cli
from alcpso.base.errors import InputError
from alcpso.solvers import solve
from tests.conftest import MINIMAL, write

H75 = ",".join(["7.5"] * 8)
SOLVE = ("solve", "--method", "sqp", "--kt", "0.5")


def run(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def refused(capsys, *argv, needle: str) -> str:
    code, out, err = run(capsys, *argv)
    assert code == 2, (code, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert needle in err, err
    return err


# ------------------------------------------------------------------------------ environment files

@pytest.mark.parametrize("edit, needle", [
    (lambda s: s.replace("total_time_s = 30.0", "total_time_s = 1e308"), "total_time_s must be at most 1e+12"),
    (lambda s: s.replace("jerk_deg_s3 = 50.0", "jerk_deg_s3 = 1e308"), "jerk_deg_s3 must be at most"),
    (lambda s: s.replace("[0.0, 12.0]", "[0.0, 1e308]"), "joints_deg[0][1] must be at most"),
    (lambda s: s.replace("total_time_s = 30.0", "total_time_s = 1e-9"), "total_time_s must be at least"),
    (lambda s: s.replace("k_t = [0.5]", "k_t = [0.5, 0.5]"), "k_t lists 0.5 twice"),
    (lambda s: s.replace("k_t = [0.5]", "k_t = [0.5, 0.5000001]"), "k_t lists 0.5 twice"),
    (lambda s: s + "[alcpso]\nc1 = 1.0\n", "[alcpso] c1 + c2 must exceed 4"),
    (lambda s: s + "[alcpso]\nlo_fraction = 20.0\n", "[alcpso] lo_fraction must be < 1"),
    (lambda s: s + "[alcpso]\nedge = \"bounce\"\n", "[alcpso] edge must be one of"),
    (lambda s: s + "[alcpso]\nparticles = 100000000000\n", "particles must be at most"),
    (lambda s: s + "[seeds]\ndefault = -1\n", "[seeds] default must be >= 0"),
    (lambda s: s.replace("k_t = [0.5]", "k_t = [0.5]\nk_e = 1.0"),
     "[objective] k_e = 1 needs a [robot] with inertias (model = \"urdf\"); a joint-space task has none"),
    (lambda s: s.replace("total_time_s = 30.0", "total_time_s = 30.0\ntorque_nm = 10.0"),
     "[limits] torque_nm needs a [robot] with inertias"),
])
def test_bad_values_in_an_environment_file(capsys, tmp_path, edit, needle):
    f = write(tmp_path, edit(MINIMAL))
    refused(capsys, "evaluate", "--env", f, "--h", "1,1,1", needle=needle)


def test_an_environment_file_that_is_not_utf8_text(capsys, tmp_path):
    f = tmp_path / "env.toml"
    f.write_bytes(b"\xff\xfe[waypoints]\x00\x81")
    refused(capsys, "evaluate", "--env", f, "--h", "1,1,1", needle="not UTF-8 text")


def test_an_environment_that_is_a_folder_or_missing(capsys, tmp_path):
    refused(capsys, "evaluate", "--env", tmp_path, "--h", "1,1,1", needle="is a directory")
    refused(capsys, "evaluate", "--env", tmp_path / "no.toml", "--h", "1,1,1", needle="not found")


# ------------------------------------------------------------------------------ numbers on the command line

@pytest.mark.parametrize("argv, needle", [
    (("evaluate", "--h", "7 5,7.5,7.5,7.5,7.5,7.5,7.5,7.5"), "'7 5'"),
    (("evaluate", "--h", "7_5,7.5,7.5,7.5,7.5,7.5,7.5,7.5"), "'7_5'"),
    (("evaluate", "--h", "nan,7.5,7.5,7.5,7.5,7.5,7.5,7.5"), "'nan'"),
    (("evaluate", "--h", "1e308,7.5,7.5,7.5,7.5,7.5,7.5,7.5"), "h must lie in"),
    (("evaluate", "--h", "1e-320,7.5,7.5,7.5,7.5,7.5,7.5,7.5"), "h must lie in"),
    (("evaluate", "--h", ",,"), "'' in"),
    (("evaluate", "--h", H75, "--alpha", "1e308"), "--alpha must be a number in"),
    (("evaluate", "--h", H75, "--alpha", "-1"), "--alpha must be a number in"),
    (("evaluate", "--h", H75, "--alpha", "nan"), "--alpha must be a number in"),
    (("evaluate", "--h", H75, "--kt", "nan"), "--kt must lie in [0, 1]"),
    ((*SOLVE, "--seed", "-1"), "--seed must be a whole number >= 0"),
    ((*SOLVE, "--seed", "1.5"), "--seed: invalid int value"),
    ((*SOLVE, "--csv", "x.csv", "--rate", "0"), "--rate must be a positive number"),
    ((*SOLVE, "--csv", "x.csv", "--rate", "inf"), "--rate must be a positive number"),
    ((*SOLVE, "--csv", "x.csv", "--rate", "1e9"), "too many to hold in memory"),
    ((*SOLVE, "--rate", "10"), "--rate goes with --csv or --rrd"),
])
def test_bad_numbers(capsys, tmp_path, monkeypatch, argv, needle):
    monkeypatch.chdir(tmp_path)
    refused(capsys, *argv, needle=needle)
    assert not list(tmp_path.iterdir())                         # nothing written


def test_extreme_but_valid_numbers_give_numbers_not_nan(capsys):
    code, out, err = run(capsys, "evaluate", "--h", ",".join(["1e-6"] * 8), "--json", "--alpha", "1e12")
    assert code == 0 and "Warning" not in err
    r = json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert np.isfinite(r["objective"]) and np.isfinite(r["constraints"]).all()
    code, out, err = run(capsys, "evaluate", "--h", ",".join(["1e12"] * 8), "--json")
    assert code == 0 and np.isfinite(json.loads(out)["objective"])


# ------------------------------------------------------------------------------ output paths

@pytest.mark.parametrize("make, needle", [
    (lambda t: t / "folder", "is a folder"),
    (lambda t: t / "file.txt" / "x.csv", "not a folder"),
    (lambda t: "", "the output path is empty"),
    (lambda t: "   ", "the output path is empty"),
])
@pytest.mark.parametrize("option", ["--csv", "--rrd"])
def test_bad_output_paths_are_refused_before_the_solve(capsys, tmp_path, make, needle, option):
    (tmp_path / "folder").mkdir()
    (tmp_path / "file.txt").write_text("mine")
    err = refused(capsys, *SOLVE, option, make(tmp_path), needle=needle)
    assert option in err
    assert (tmp_path / "file.txt").read_text() == "mine" and not any((tmp_path / "folder").iterdir())


def test_an_unwritable_place_is_refused_before_the_solve(capsys, tmp_path):
    if os.geteuid() == 0:
        target = "/proc/alcpso.csv"                       # root can write anywhere but in /proc
    else:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        target = ro / "x.csv"
    refused(capsys, *SOLVE, "--csv", target, needle="cannot write")


def test_csv_and_rrd_on_one_file_or_both_on_stdout(capsys, tmp_path):
    refused(capsys, *SOLVE, "--csv", tmp_path / "a", "--rrd", tmp_path / "a", needle="same file")
    refused(capsys, *SOLVE, "--csv", "-", "--json", needle="standard output")


def test_csv_to_standard_output(capsys):
    code, out, err = run(capsys, *SOLVE, "--csv", "-", "--rate", "2")
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0].startswith("t,q1,v1,a1,jerk1") and float(lines[1].split(",")[0]) == 0.0
    assert "objective" in err                                  # the summary goes to stderr then


def test_csv_writes_through_a_symlink_keeps_mode_and_hard_links(capsys, tmp_path):
    real = tmp_path / "real.csv"
    real.write_text("old")
    real.chmod(0o600)
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    assert run(capsys, *SOLVE, "--csv", link, "--rate", "1")[0] == 0
    assert link.is_symlink() and real.read_text().startswith("t,q1")
    assert stat.S_IMODE(real.stat().st_mode) == 0o600
    other = tmp_path / "other.csv"
    os.link(real, other)
    assert run(capsys, *SOLVE, "--csv", real, "--rate", "2")[0] == 0
    assert os.path.samefile(real, other) and other.read_text() == real.read_text()


def test_csv_to_a_device(capsys):
    code, out, err = run(capsys, *SOLVE, "--csv", "/dev/null", "--rate", "1")
    assert code == 0 and os.path.exists("/dev/null") and stat.S_ISCHR(os.stat("/dev/null").st_mode)


# ------------------------------------------------------------------------------ the Python API

@pytest.mark.parametrize("kwargs, needle", [
    ({"alpha": -1.0}, "alpha must be a number"),
    ({"alpha": float("nan")}, "alpha must be a number"),
    ({"k_t": 2.0}, "k_t must lie in"),
])
def test_the_api_refuses_what_the_cli_refuses(env, kwargs, needle):
    with pytest.raises(InputError, match=needle):
        alcpso.TimeJerkProblem.from_environment(env, **kwargs)


@pytest.mark.parametrize("seed", [-1, 1.5, True, "7"])
def test_solve_refuses_a_bad_seed(env, paper_problem, seed):
    with pytest.raises(InputError, match="seed must be a whole number >= 0"):
        solve(paper_problem, "sqp", env, seed=seed)


def test_solve_refuses_a_path_where_an_environment_belongs(paper_problem):
    with pytest.raises(InputError, match="env must be an alcpso.Environment"):
        solve(paper_problem, "sqp", "environment.toml")
    with pytest.raises(InputError, match="unknown method"):
        solve(paper_problem, "newton")


def test_overrides_are_validated_like_the_file():
    with pytest.raises(InputError, match=r"\[sqp\] starts must be >= 1"):
        alcpso.load(overrides={"sqp": {"starts": 0}})
    with pytest.raises(InputError, match="unknown key"):
        alcpso.load(overrides={"sqp": {"start": 3}})
    with pytest.raises(InputError, match="must map keys to values"):
        alcpso.load(overrides={"sqp": 3})


# ------------------------------------------------------------------------------ the inverse kinematics

@pytest.mark.parametrize("old, new, needle", [
    ("radius_mm = 400.0", "radius_mm = 4000.0", "beyond the arm's reach"),
    ("ramp_time_s = 0.1", "ramp_time_s = 1e-300", "ramp_time_s must be at least"),
    ("rtol = 1e-10", "rtol = 1e-300", "[ik] rtol must lie in"),
    ("turn_deg = 360.0", "turn_deg = 1e300", "turn_deg must be at most"),
    ("damping = 1.0", "damping = 1e-300", "the IK integration failed"),
])
def test_an_ik_that_cannot_work_says_why(capsys, tmp_path, monkeypatch, old, new, needle):
    # a loaded machine can make the failing integration last past the first progress line: not what is tested here
    monkeypatch.setattr(alcpso.task.ik, "_PROGRESS_AFTER_S", math.inf)
    text = alcpso.base.resources.default_environment().read_text(encoding="utf-8")
    assert old in text
    f = tmp_path / "env.toml"
    f.write_text(text.replace(old, new, 1))
    refused(capsys, "ik", "--env", f, needle=needle)
