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


def test_the_ros2_bag_holds_the_same_message_on_the_controllers_topic(ur5, tmp_path):
    """--trajectory-out OUT.mcap: one CDR message with its full definition (what ros2 bag play and Foxglove
    read), equal to the YAML's message field by field, bit for bit."""
    pytest.importorskip("mcap_ros2")
    from mcap.reader import make_reader

    from alcpso.ros import bag

    env, path, out = ur5
    task = resources.data("problems", "ur5_torque.toml")
    with contextlib.redirect_stdout(io.StringIO()):
        assert cli.main(["solve", "--env", str(task), "--trajectory-out", str(tmp_path / "plan.mcap")]) == 0
    msg = bag.read(tmp_path / "plan.mcap")
    assert msg.pop("topic") == "/joint_trajectory_controller/joint_trajectory"
    assert msg == yaml.safe_load(path.read_text().split("\n---\n")[0])
    with open(tmp_path / "plan.mcap", "rb") as f:
        reader = make_reader(f)
        header, summary = reader.get_header(), reader.get_summary()
    assert header.profile == "ros2"
    (schema,) = summary.schemas.values()
    (channel,) = summary.channels.values()
    assert (schema.name, schema.encoding, channel.message_encoding) == ("trajectory_msgs/msg/JointTrajectory",
                                                                       "ros2msg", "cdr")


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
    (["--trajectory-out", "plan.txt"], "give a name ending in .yaml or .mcap"),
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


UR5_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
              "wrist_3_joint"]


def ur5_limits_yaml(folder, drop=None):
    """MoveIt's joint_limits.yaml with ur5_torque's limits (90 deg/s, 360 deg/s², 1800 deg/s³) in SI."""
    lines = ["joint_limits:"]
    for name in UR5_JOINTS:
        lines.append(f"  {name}:")
        for kind, value in (("velocity", 90.0), ("acceleration", 360.0), ("jerk", 1800.0)):
            on = "false" if kind == drop else "true"
            lines += [f"    has_{kind}_limits: {on}", f"    max_{kind}: {float(np.deg2rad(value))!r}"]
    path = folder / "joint_limits.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def retime(*argv):
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = cli.main(["retime", *map(str, argv)])
    return code, stdout.getvalue()


def test_retime_of_a_joint_path_holds_every_limit_at_1khz(ur5, tmp_path):
    """The plan's own JointTrajectory, its times dropped, retimed on the URDF with joint_limits.yaml:
    the waypoints are its plan points, every 1 kHz sample within the limits, and without the torque
    limits it is no slower; the same path as a CSV of joint names gives the same answer."""
    env, plan, solved = ur5
    urdf = resources.data("robots", "ur5_inertial.urdf")
    limits = ur5_limits_yaml(tmp_path)
    code, out = retime("--path", plan, "--urdf", urdf, "--joint-limits", limits, "--json",
                       "--csv", tmp_path / "t.csv", "--rate", 1000)
    assert code == 0
    r = json.loads(out)
    msg = yaml.safe_load(plan.read_text().split("\n---\n")[0])
    np.testing.assert_allclose(np.array(r["plan_points_deg"]),
                               np.rad2deg([p["positions"] for p in msg["points"]]).T, rtol=1e-15, atol=1e-12)
    assert r["feasible"] and r["csv_check"]["worst_ratio"] <= 1 + 1e-9
    header = (tmp_path / "t.csv").read_text().split("\n", 1)[0].split(",")      # the path's joints name the columns
    assert header == ["t", *(f"{k}_{n}" for n in UR5_JOINTS for k in ("q", "v", "a", "jerk")),
                      *(f"tau_{n}" for n in UR5_JOINTS)]
    assert r["total_time"] <= solved["total_time"] + 1e-9
    csv_path = tmp_path / "path.csv"
    rows = [",".join(UR5_JOINTS)] + [",".join(repr(x) for x in p["positions"]) for p in msg["points"]]
    csv_path.write_text("\n".join(rows) + "\n")
    code, out = retime("--path", csv_path, "--urdf", urdf, "--joint-limits", limits, "--json")
    assert code == 0 and json.loads(out)["h"] == r["h"]


@pytest.mark.parametrize("edit, extra, needle", [
    (lambda rows: rows, ["--max-time", "-1"], "--max-time must be a positive number of seconds"),
    (lambda rows: ["elbow_joint,shoulder_lift_joint"] + [",".join(r.split(",")[2:0:-1]) for r in rows[1:]], [],
     "chain"),
    (lambda rows: [rows[0].replace("shoulder_pan_joint", "nope")] + rows[1:], [], "joint 'nope' is not a joint"),
    (lambda rows: rows[:2] + ["0,0,0,x,0,0"], [], "waypoint 2, joint 'wrist_1_joint': 'x' is not a finite number"),
    (lambda rows: rows[:2] + ["0,0,0"], [], "waypoint 2 has 3 values for 6 joints"),
    (lambda rows: rows[:2], [], "1 waypoints; a path needs 2"),
    (lambda rows: rows, ["--no-limits"], "--joint-limits is needed"),
    (lambda rows: rows, ["--drop-jerk"], "has no has_jerk_limits: true with max_jerk"),
])
def test_bad_retime_input_is_one_line(edit, extra, needle, tmp_path, capsys):
    pytest.importorskip("pinocchio")
    rows = [",".join(UR5_JOINTS), "0,-1.5,1.5,-1.5,-1.5,0", "0.2,-1.4,1.4,-1.6,-1.5,0.1", "0.4,-1.3,1.3,-1.7,-1.5,0.2"]
    path = tmp_path / "path.csv"
    path.write_text("\n".join(edit(rows)) + "\n")
    limits = ur5_limits_yaml(tmp_path, drop="jerk" if "--drop-jerk" in extra else None)
    flags = [] if "--no-limits" in extra else ["--joint-limits", str(limits)]
    extra = [e for e in extra if e not in ("--no-limits", "--drop-jerk")]
    code = cli.main(["retime", "--path", str(path), "--urdf", str(resources.data("robots", "ur5_inertial.urdf")),
                     *flags, *extra])
    err = capsys.readouterr().err
    first, *rest = needle.split(" ... ")
    assert code == 2 and first in err and all(r in err for r in rest) and err.count("\n") == 1, err


def _moving_path(folder, first: dict, last: dict | None = None):
    """A JointTrajectory of 4 UR5 waypoints whose first (and last) point carries the given rates."""
    rows = [[0.0, -1.5, 1.5, -1.5, -1.5, 0.0], [0.2, -1.4, 1.4, -1.6, -1.5, 0.1], [0.4, -1.3, 1.3, -1.7, -1.5, 0.2],
            [0.5, -1.2, 1.2, -1.7, -1.4, 0.3]]
    points = [{"positions": r} for r in rows]
    points[0].update(first)
    points[-1].update(last or {})
    path = folder / "moving.yaml"
    path.write_text(yaml.safe_dump({"joint_names": UR5_JOINTS, "points": points}))
    return path


def test_retime_from_a_moving_robot_starts_in_its_state(tmp_path):
    """The first point's velocities and accelerations (and the last's) are the plan's own at t = 0 (and
    at the end) to 1e-12, read back from the JointTrajectory written; every limit holds at 1 kHz."""
    pytest.importorskip("pinocchio")
    v0 = np.deg2rad([27.0, -18.0, 9.0, 0.0, 4.5, -13.5])            # up to 0.3 of 90 deg/s
    a0 = np.deg2rad([72.0, 0.0, -36.0, 18.0, 0.0, 9.0])             # up to 0.2 of 360 deg/s^2
    v1 = np.deg2rad([9.0, 9.0, 0.0, 0.0, 0.0, -9.0])
    path = _moving_path(tmp_path, {"velocities": v0.tolist(), "accelerations": a0.tolist()},
                        {"velocities": v1.tolist()})
    out = tmp_path / "plan.yaml"
    code, text = retime("--path", path, "--urdf", resources.data("robots", "ur5_inertial.urdf"),
                        "--joint-limits", ur5_limits_yaml(tmp_path), "--method", "sqp", "--json",
                        "--csv", tmp_path / "t.csv", "--rate", 1000, "--trajectory-out", out)
    assert code == 0
    r = json.loads(text)
    assert r["feasible"] and r["csv_check"]["worst_ratio"] <= 1 + 1e-9
    msg = yaml.safe_load(out.read_text().split("\n---\n")[0])
    first, last = msg["points"][0], msg["points"][-1]
    np.testing.assert_allclose(first["velocities"], v0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(first["accelerations"], a0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(last["velocities"], v1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(last["accelerations"], 0.0, rtol=0, atol=1e-12)
    rest = _moving_path(tmp_path, {"velocities": [0.0] * 6, "accelerations": []})    # zeros and [] are at rest
    code, still = retime("--path", rest, "--urdf", resources.data("robots", "ur5_inertial.urdf"),
                         "--joint-limits", ur5_limits_yaml(tmp_path), "--method", "sqp", "--json")
    assert code == 0 and json.loads(still)["total_time"] != r["total_time"]


@pytest.mark.parametrize("first, needle", [
    ({"velocities": [0.1, 0.2]}, "the start point's velocities must be 6 numbers, one per joint"),
    ({"accelerations": [0.0, 0.0, "x", 0.0, 0.0, 0.0]}, "joint 'elbow_joint': 'x' is not a finite number"),
    ({"velocities": [3.0, 0.0, 0.0, 0.0, 0.0, 0.0]},
     "the start point's velocities of joint 'shoulder_pan_joint', 3, is beyond its limit 1.5708 (SI)"),
])
def test_a_bad_moving_state_is_one_line(first, needle, tmp_path, capsys):
    pytest.importorskip("pinocchio")
    code = cli.main(["retime", "--path", str(_moving_path(tmp_path, first)),
                     "--urdf", str(resources.data("robots", "ur5_inertial.urdf")),
                     "--joint-limits", str(ur5_limits_yaml(tmp_path))])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and err.count("\n") == 1, err
