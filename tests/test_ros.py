"""``solve --trajectory-out``: the plan as trajectory_msgs/JointTrajectory. Read back with PyYAML and played
as a joint trajectory controller plays it (the quintic that matches q, v, a at both ends of a segment,
written here), it is the planned trajectory at 1 kHz, in SI units, within every limit."""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from alcpso import cli
from alcpso.base import resources
from alcpso.models.dynamics import along
from alcpso.task import environment
from alcpso.task.problem import TimeJerkProblem

yaml = pytest.importorskip("yaml")


def quintic(t0, t1, p0, p1, t):
    """q, v, a, jerk at times t of the quintic with (q, v, a) = p0 at t0 and p1 at t1 (per joint)."""
    T = t1 - t0
    q0, v0, a0 = p0
    q1, v1, a1 = p1
    c0, c1, c2 = q0, v0, a0 / 2
    h = q1 - (c0 + c1 * T + c2 * T ** 2)
    g = v1 - (c1 + 2 * c2 * T)
    k = a1 - 2 * c2
    c3 = (10 * h - 4 * g * T + k * T ** 2 / 2) / T ** 3
    c4 = (-15 * h + 7 * g * T - k * T ** 2) / T ** 4
    c5 = (6 * h - 3 * g * T + k * T ** 2 / 2) / T ** 5
    s = (t - t0)[:, None]
    q = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
    v = c1 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))
    a = 2 * c2 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))
    j = 6 * c3 + s * (24 * c4 + s * 60 * c5)
    return q, v, a, j


def played(msg, rate_hz=1000.0):
    """The message played by a quintic-interpolating controller at ``rate_hz``: times and q, v, a, jerk."""
    times = np.array([p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in msg["points"]])
    state = [np.array([p[k] for k in ("positions", "velocities", "accelerations")]) for p in msg["points"]]
    t = np.append(np.arange(0.0, times[-1], 1.0 / rate_hz), times[-1])
    out = [np.empty((t.size, len(msg["joint_names"]))) for _ in range(4)]
    seg = np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 2)
    for i in range(times.size - 1):
        at = seg == i
        for o, x in zip(out, quintic(times[i], times[i + 1], state[i], state[i + 1], t[at])):
            o[at] = x
    return t, out


@pytest.fixture(scope="module")
def ur5(tmp_path_factory):
    pytest.importorskip("pinocchio")
    folder = tmp_path_factory.mktemp("ros")
    task = resources.data("problems", "ur5_torque.toml")
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = cli.main(["solve", "--env", str(task), "--trajectory-out", str(folder / "plan.yaml"), "--json"])
    assert code == 0
    return environment.load(task), folder / "plan.yaml", json.loads(stdout.getvalue())


def test_a_controller_playing_the_file_plays_the_plan(ur5):
    env, path, out = ur5
    msg = yaml.safe_load(path.read_text().split("\n---\n")[0])
    assert msg["joint_names"] == ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
                                  "wrist_2_joint", "wrist_3_joint"]
    p = TimeJerkProblem.from_environment(env)
    np.testing.assert_allclose(np.array(out["plan_points_deg"]), p.waypoints, atol=0)
    traj = p.trajectory(np.array(out["h"]))
    assert len(msg["points"]) == traj.knot_times.size
    t, (q, v, a, j) = played(msg)
    planned = [np.deg2rad(traj(t, k)) for k in range(4)]
    # SI units. time_from_start keeps whole nanoseconds: a point sits up to 0.5 ns past its knot, in the
    # next cubic, so the segment before it ends on a jerk step of 0.5 ns (a off by |jerk step| x 0.5 ns)
    for name, ours, theirs, tol in zip(("q", "v", "a"), (q, v, a), planned, (1e-9, 1e-9, 1e-7)):
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=tol, err_msg=name)
    limits = env.limits
    for values, bound in ((v, limits.velocity_deg_s), (a, limits.acceleration_deg_s2), (j, limits.jerk_deg_s3)):
        assert (np.abs(values) <= np.deg2rad(np.asarray(bound)) * (1 + 1e-6)).all()
    tau = along(p.dynamics, {"position": np.rad2deg(q), "velocity": np.rad2deg(v), "acceleration": np.rad2deg(a)})
    assert (np.abs(tau) <= np.asarray(limits.torque_nm) * (1 + 1e-6)).all()
    efforts = np.array([pt["effort"] for pt in msg["points"]])
    knots = np.array([pt["time_from_start"]["sec"] + 1e-9 * pt["time_from_start"]["nanosec"] for pt in msg["points"]])
    assert np.abs(knots - traj.knot_times).max() <= 0.5e-9 + 1e-15
    expected = p.dynamics.torques(*(traj(knots, k) for k in range(3)))
    np.testing.assert_allclose(efforts, expected, rtol=1e-12, atol=1e-9)


def test_every_number_reads_back_as_the_same_double(ur5):
    """YAML 1.1 reads 1e-05 as text: every float keeps a point before its exponent, and repr's digits."""
    _, path, _ = ur5
    text = path.read_text()
    msg = yaml.safe_load(text.split("\n---\n")[0])
    for point in msg["points"]:
        for key in ("positions", "velocities", "accelerations", "effort"):
            assert all(isinstance(x, float) for x in point[key]), (key, point[key])
        assert isinstance(point["time_from_start"]["sec"], int)
        assert 0 <= point["time_from_start"]["nanosec"] < 10 ** 9


@pytest.mark.parametrize("argv, needle", [
    (["--trajectory-out", "plan.txt"], "give a name ending in .yaml"),
    (["--trajectory-out", "-", "--json"], "only one of --json, --csv -, --rrd -, --trajectory-out -"),
    (["--trajectory-out", "x.yaml", "--csv", "x.yaml"], "--csv and --trajectory-out name the same file"),
])
def test_bad_trajectory_out_is_one_line_before_the_solve(argv, needle, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["solve", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1, err
    assert list(tmp_path.iterdir()) == []


def test_an_arm_without_joint_names_and_standard_output(capsys):
    """The paper's planar arm has no URDF names: q1, q2, q3, and '-' writes the message to stdout."""
    assert cli.main(["solve", "--method", "sqp", "--trajectory-out", "-"]) == 0
    out = capsys.readouterr().out
    msg = yaml.safe_load(out.split("\n---\n")[0])
    assert msg["joint_names"] == ["q1", "q2", "q3"] and len(msg["points"]) == 9
    assert msg["points"][0]["effort"] == [] and msg["points"][-1]["time_from_start"]["sec"] == 26
