"""The controller's file (``solve --csv``, ``samples.write_csv``): a column is its kind and its joint's name,
so a URDF arm's columns are its joints' (``q_panda_joint1``) and an arm without names keeps the numbered
header (``q1``) bit for bit; ``read_csv`` reads both back, and a header it cannot read is one line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from alcpso import cli
from alcpso.base import resources
from alcpso.base.errors import InputError
from alcpso.models import samples
from alcpso.task import environment
from alcpso.task.problem import TimeJerkProblem
from tests.conftest import MINIMAL, write

# the Panda's movable joints from panda_link0 to panda_link8, base first, as its URDF names them
PANDA = [f"panda_joint{j}" for j in range(1, 8)]
PANDA_START = [0.0, -6.08, 0.0, -130.49, 0.0, 124.41, 45.0]
KINDS = ("q", "v", "a", "jerk")


def panda_task(folder):
    """Two plan points of the Panda with inertias, 10 degrees apart on every joint: a solve of a second."""
    urdf = resources.data("robots", "panda_inertial.urdf")
    table = [[s, s + 10.0] for s in PANDA_START]
    return write(folder, f"""
        [robot]
        model = "urdf"
        urdf = "{urdf}"
        base_link = "panda_link0"
        tip_link = "panda_link8"
        start_deg = {PANDA_START}
        [waypoints]
        source = "table"
        joints_deg = {table}
        [limits]
        velocity_deg_s = 90.0
        acceleration_deg_s2 = 360.0
        jerk_deg_s3 = 1800.0
        total_time_s = 60.0
        [objective]
        alpha = 100.0
        k_t = [1.0]
        """)


def solve(capsys, *argv):
    code = cli.main(["solve", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


def header(path) -> str:
    return path.read_text().split("\n", 1)[0]


def test_a_urdf_arms_columns_are_its_joints_and_read_back(tmp_path, capsys):
    """solve --csv on the Panda: every column named by its URDF joint, in the chain's order, the torques
    last; read_csv gives back the trajectory's own samples (to the file's 12 digits) and the names."""
    pytest.importorskip("pinocchio")
    task, out = panda_task(tmp_path), tmp_path / "panda.csv"
    code, stdout, err = solve(capsys, "--env", task, "--kt", "1", "--json", "--csv", out, "--rate", "200")
    assert code == 0, err
    assert header(out) == ",".join(["t", *(f"{k}_{n}" for n in PANDA for k in KINDS), *(f"tau_{n}" for n in PANDA)])
    t, read = samples.read_csv(out)
    assert samples.csv_joint_names(out) == PANDA
    env = environment.load(task)
    expected_t, expected = TimeJerkProblem.from_environment(env).trajectory(
        np.array(json.loads(stdout)["h"])).sample(200.0)
    np.testing.assert_allclose(t, expected_t, rtol=1e-11, atol=1e-12)
    assert set(read) == {"position", "velocity", "acceleration", "jerk"}
    for key, values in read.items():
        assert values.shape == (t.size, 7)
        scale = np.abs(expected[key]).max()
        np.testing.assert_allclose(values, expected[key], rtol=1e-11, atol=1e-11 * scale, err_msg=key)


def test_a_urdf_name_the_header_cannot_hold_is_refused_before_the_solve(tmp_path, capsys):
    pytest.importorskip("pinocchio")
    urdf = resources.data("robots", "panda_inertial.urdf").read_text().replace("panda_joint3", "panda,joint3")
    (tmp_path / "comma.urdf").write_text(urdf)
    task = panda_task(tmp_path)
    task.write_text(task.read_text().replace(str(resources.data("robots", "panda_inertial.urdf")),
                                             str(tmp_path / "comma.urdf")))
    out = tmp_path / "x.csv"
    code, stdout, err = solve(capsys, "--env", task, "--csv", out)
    assert code == 2 and stdout == "" and not out.exists()
    assert err.strip().splitlines() == ["alcpso: error: --csv: the URDF's joint names: 'panda,joint3' holds a "
                                        "comma, quote or newline, which the CSV header cannot hold"]


def test_a_numbered_arms_header_is_unchanged(tmp_path, capsys):
    """An arm without joint names (the PUMA's DH table, a task without a robot) keeps t, q1, v1, a1, jerk1."""
    out = tmp_path / "puma.csv"
    code, _, err = solve(capsys, "--env", resources.data("problems", "puma560_circle.toml"), "--csv", out,
                         "--rate", "20")
    assert code == 0, err
    assert header(out) == "t," + ",".join(f"{k}{j}" for j in range(1, 7) for k in KINDS)
    assert samples.csv_joint_names(out) is None and samples.read_csv(out)[1]["jerk"].shape[1] == 6
    code, _, err = solve(capsys, "--env", write(tmp_path, MINIMAL), "--csv", out, "--rate", "20")
    assert code == 0, err
    assert header(out) == "t,q1,v1,a1,jerk1,q2,v2,a2,jerk2"


def two_joints():
    import tomllib

    p = TimeJerkProblem.from_environment(environment.from_dict(tomllib.loads(MINIMAL)))
    return p.trajectory(p.uniform_start())


def test_named_and_numbered_files_read_the_same(tmp_path):
    """The same trajectory written with names and without: the same samples, only the header differs;
    names that are numbers are the numbered header, and csv_joint_names gives what write_csv was given."""
    traj = two_joints()
    t, written = samples.write_csv(tmp_path / "n.csv", traj, 10.0, joint_names=("elbow", "wrist 2"))
    samples.write_csv(tmp_path / "q.csv", traj, 10.0)
    samples.write_csv(tmp_path / "1.csv", traj, 10.0, joint_names=["1", "2"])
    assert header(tmp_path / "n.csv") == ("t,q_elbow,v_elbow,a_elbow,jerk_elbow,"
                                         "q_wrist 2,v_wrist 2,a_wrist 2,jerk_wrist 2")
    assert (tmp_path / "1.csv").read_bytes() == (tmp_path / "q.csv").read_bytes()
    assert (tmp_path / "n.csv").read_text().split("\n")[1:] == (tmp_path / "q.csv").read_text().split("\n")[1:]
    assert samples.csv_joint_names(tmp_path / "n.csv") == ["elbow", "wrist 2"]
    assert samples.csv_joint_names(tmp_path / "q.csv") is None
    for name in ("n.csv", "q.csv"):
        times, read = samples.read_csv(tmp_path / name)
        np.testing.assert_allclose(times, t, rtol=1e-11)
        for key in read:
            np.testing.assert_allclose(read[key], written[key], rtol=1e-11, atol=1e-11, err_msg=key)


@pytest.mark.parametrize("names, needle", [
    (("a",), "1 names for 2 joints"),
    (("a", "b", "c"), "3 names for 2 joints"),
    (("a", "a"), "'a' names two joints"),
    (("a", "b,c"), "comma, quote or newline"),
    (("a", 'b"'), "comma, quote or newline"),
    (("a", "b\nc"), "comma, quote or newline"),
    (("a", ""), "not a joint name"),
])
def test_bad_joint_names_are_refused_in_one_line(tmp_path, names, needle):
    out = tmp_path / "x.csv"
    with pytest.raises(InputError, match=needle) as e:
        samples.write_csv(out, two_joints(), 10.0, joint_names=names)
    assert "\n" not in str(e.value).replace("b\nc", "") and not out.exists()


@pytest.mark.parametrize("text, column", [
    ("x,q1,v1,a1,jerk1", "column 1 is 'x', not 't'"),
    ("t", "column 2 is missing, not a joint's q column"),
    ("t,v1,q1,a1,jerk1", "column 2 is 'v1', not a joint's q column"),
    ("t,q1,v1,a1", "column 5 is missing, not 'jerk1'"),
    ("t,q_a,v_b,a_a,jerk_a", "column 3 is 'v_b', not 'v_a'"),
    ("t,q1,v1,a1,jerk1,q1,v1,a1,jerk1", "column 6 is 'q1'"),
    ("t,q1,v1,a1,jerk1,tau2", "column 6 is 'tau2', not 'tau1'"),
    ("t,q_a,v_a,a_a,jerk_a,tau_a,extra", "column 7 is 'extra', not the end of the header"),
    ("t,q1,v1,a1,jerk1,position", "column 6 is 'position', not 'tau1' or a next joint's q column"),
])
def test_a_header_it_cannot_read_is_one_line_naming_the_file_and_the_column(tmp_path, text, column):
    f = tmp_path / "bad.csv"
    f.write_text(text + "\n" + ",".join(["0"] * len(text.split(","))) + "\n")
    for read in (samples.read_csv, samples.csv_joint_names):
        with pytest.raises(InputError) as e:
            read(f)
        message = str(e.value)
        assert message.startswith(f"{f}: ") and column in message and "\n" not in message, message


def test_rows_that_do_not_fit_the_header_are_refused(tmp_path):
    f = tmp_path / "short.csv"
    f.write_text("t,q1,v1,a1,jerk1\n0,1,2,3\n")
    with pytest.raises(InputError, match="rows of 4 values under a header of 5 columns"):
        samples.read_csv(f)
