"""Robots from DH tables and URDF files, paths in the plane and in space, the generalised IK, the path
accuracy, and the task files of data/problems: checked against Pinocchio, finite differences and closed
forms."""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from alcpso import cli, schema
from alcpso.base import resources
from alcpso.base.errors import InputError
from alcpso.models import paths, robot
from alcpso.models.robot import DHArm, PlanarArm
from alcpso.solvers import solve
from alcpso.task import accuracy, environment, ik, waypoints
from alcpso.task.problem import TimeJerkProblem
from tests.conftest import LIMITS, write

PROBLEMS = ("puma560_circle", "ur5_polyline", "planar4_line")
# a 6-joint arm with every DH parameter nonzero somewhere, offsets included
RANDOM_DH = ((120.0, 90.0, 300.0, 10.0), (400.0, 0.0, -50.0, -20.0), (30.0, -90.0, 120.0, 5.0),
             (0.0, 90.0, 410.0, 0.0), (15.0, -90.0, 0.0, 30.0), (0.0, 0.0, 90.0, -45.0))


def problem_file(name: str):
    return resources.data("problems", f"{name}.toml")


def needs(name: str) -> None:
    if name.startswith("ur5"):
        pytest.importorskip("pinocchio")


def dh_as_urdf(rows, folder, name="arm.urdf") -> str:
    """Standard DH rows written as a URDF: joint i turns about z of frame i-1; the fixed part
    Rz(offset) Tz(d) Tx(a) Rx(alpha) of row i is the origin of joint i+1 (or of the tool)."""
    body = ['<?xml version="1.0"?>', '<robot name="dh">', '<link name="base"/>']
    prev = None
    for i in range(len(rows) + 1):
        if prev is None:
            xyz, rpy = "0 0 0", "0 0 0"
        else:
            a, al, d, off = prev
            o = math.radians(off)
            xyz = f"{a * math.cos(o) / 1000!r} {a * math.sin(o) / 1000!r} {d / 1000!r}"
            rpy = f"{math.radians(al)!r} 0 {o!r}"
        child = f"l{i + 1}" if i < len(rows) else "tool"
        body.append(f'<link name="{child}"/>')
        kind = "revolute" if i < len(rows) else "fixed"
        parent = "base" if i == 0 else f"l{i}"
        body.append(f'<joint name="j{i + 1}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
                    f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="0 0 1"/>'
                    '<limit lower="-7" upper="7" effort="1" velocity="1"/></joint>')
        if i < len(rows):
            prev = rows[i]
    body.append("</robot>")
    f = folder / name
    f.write_text("\n".join(body))
    return str(f)




# -- robots --------------------------------------------------------------------------------------

def test_dh_matches_pinocchio_on_the_same_arm_as_urdf(tmp_path):
    pytest.importorskip("pinocchio")
    dh = DHArm(RANDOM_DH)
    urdf = robot.URDFArm(dh_as_urdf(RANDOM_DH, tmp_path), "base", "tool")
    q = np.random.default_rng(3).uniform(-np.pi, np.pi, size=(20, 6))
    scale = np.abs(dh.forward(q)).max()
    for name in ("forward", "joint_positions", "jacobian"):
        a, b = getattr(dh, name)(q), getattr(urdf, name)(q)
        assert a.shape == b.shape
        np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9 * scale, err_msg=name)
    for name in ("orientation", "angular_jacobian"):
        np.testing.assert_allclose(getattr(urdf, name)(q), getattr(dh, name)(q), rtol=1e-9, atol=1e-12)


def test_ur5_urdf_is_the_published_dh_table():
    pytest.importorskip("pinocchio")
    ur5 = robot.URDFArm(resources.data("robots", "ur5.urdf"), "base_link", "tool0")
    dh = DHArm(((0, 90, 89.159, 0), (-425, 0, 0, 0), (-392.25, 0, 0, 0), (0, 90, 109.15, 0),
                (0, -90, 94.65, 0), (0, 0, 82.3, 0)))
    q = np.random.default_rng(4).uniform(-np.pi, np.pi, size=(10, 6))
    np.testing.assert_allclose(ur5.forward(q), dh.forward(q), rtol=1e-9, atol=1e-9)
    # all joints at zero: the arm lies stretched along -x, the tool at (-817.25, -191.45, -5.491) mm
    np.testing.assert_allclose(ur5.forward(np.zeros(6)), [-817.25, -191.45, 89.159 - 94.65], atol=1e-9)


def test_puma560_closed_form_at_zero():
    rows = tomllib.loads(resources.data("robots", "puma560.toml").read_text())["robot"]["dh"]
    arm = DHArm(tuple(map(tuple, rows)))
    # q = 0: upper arm along x (431.8 + 20.3), shoulder offset -150.05 in y, forearm 431.8 and tool 100 up
    np.testing.assert_allclose(arm.forward(np.zeros(6)), [452.1, -150.05, 531.8], atol=1e-9)


@pytest.mark.parametrize("kind", ["dh", "urdf", "planar"])
def test_jacobians_match_central_differences(kind, tmp_path):
    if kind == "urdf":
        pytest.importorskip("pinocchio")
        arm = robot.URDFArm(dh_as_urdf(RANDOM_DH, tmp_path), "base", "tool")
    elif kind == "dh":
        arm = DHArm(RANDOM_DH)
    else:
        arm = PlanarArm((3.0, 2.0, 1.5))
    rng = np.random.default_rng(7)
    q = rng.uniform(-np.pi, np.pi, size=(3, arm.joints))
    J, W = arm.jacobian(q), arm.angular_jacobian(q)
    assert J.shape == (3, arm.dimension, arm.joints)
    step = 1e-6
    for k in range(arm.joints):
        dq = step * np.eye(arm.joints)[k]
        fd = (arm.forward(q + dq) - arm.forward(q - dq)) / (2 * step)
        np.testing.assert_allclose(J[..., k], fd, rtol=1e-6, atol=1e-6 * np.abs(J).max())
        Rp, Rm = arm.orientation(q + dq), arm.orientation(q - dq)
        if arm.dimension == 2:
            w = (Rp - Rm) / (2 * step)
        else:                                         # Ṙ Rᵀ = [ω]×
            S = (Rp - Rm) / (2 * step) @ np.swapaxes(arm.orientation(q), -1, -2)
            w = np.stack([S[..., 2, 1], S[..., 0, 2], S[..., 1, 0]], axis=-1)
        np.testing.assert_allclose(W[..., k], w, atol=1e-7)


def test_planar_arm_as_urdf_gives_the_same_plan_points(tmp_path, env):
    """The paper's arm as a URDF (joints about z, links along x) and a circle in space in the plane
    z = 0: the same plan points as the planar model (both circles start where the start tip projects)."""
    pytest.importorskip("pinocchio")
    L = env.robot.link_lengths_mm
    rows = tuple((length, 0.0, 0.0, 0.0) for length in L)
    dh_as_urdf(rows, tmp_path)  # arm.urdf, read by urdf.toml below
    common = f"""
[path]
radius_mm = 400.0
turn_deg = 360.0
ramp_deg = 60.0
ramp_time_s = 0.1
plan_points = 7
{{center}}
[ik]
additional_task = [1.0, 1.0, 0.0]
task_weights = {{weights}}
{LIMITS}"""
    planar = write(tmp_path, f"[robot]\nlink_lengths_mm = {list(L)}\nstart_deg = {list(env.robot.start_deg)}\n"
                       + common.format(center="center_mm = [3600.0, 0.0]", weights="[1.0, 1.0, 1.0]"), "planar.toml")
    spatial = write(tmp_path, f'[robot]\nmodel = "urdf"\nurdf = "arm.urdf"\nbase_link = "base"\n'
                        f'tip_link = "tool"\nstart_deg = {list(env.robot.start_deg)}\n'
                        + common.format(center="center_mm = [3600.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]",
                                        weights="[1.0, 1.0, 1.0, 1.0]"), "urdf.toml")
    a = waypoints.plan_points(environment.load(planar))
    b = waypoints.plan_points(environment.load(spatial))
    assert a.shape == b.shape == (3, 7)
    np.testing.assert_allclose(b, a, atol=1e-6)
    # and the planar circle without start_angle_deg is the paper's (its start tip is 0.06 mm below y = 0)
    np.testing.assert_allclose(a, waypoints.plan_points(env.with_changes(waypoints=schema.Waypoints("ik", None))),
                               atol=0.02)


# -- paths and the IK along them -------------------------------------------------------------------

def arc_parameter(path, p) -> np.ndarray:
    """Independent arc-length position of points on a polyline (nearest segment, projected)."""
    pts = np.asarray(path.points_mm, dtype=float)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    start = np.concatenate([[0.0], np.cumsum(seg)])
    out = []
    for x in p:
        best = None
        for k in range(len(seg)):
            u = pts[k + 1] - pts[k]
            lam = np.clip((x - pts[k]) @ u / (u @ u), 0, 1)
            d = np.linalg.norm(x - pts[k] - lam * u)
            if best is None or d < best[0]:
                best = (d, start[k] + lam * seg[k])
        out.append(best[1])
    return np.array(out)


@pytest.mark.parametrize("name", PROBLEMS)
def test_ik_plan_points_on_the_path_equally_spaced(name):
    needs(name)
    env = environment.load(problem_file(name))
    arm, path = waypoints.task_of(env)
    times, q = waypoints.path_plan_points(env)
    tip = arm.forward(np.deg2rad(q.T))
    assert np.all(path.distance(tip) < 0.1)
    np.testing.assert_allclose(tip, path.plan_positions(), atol=0.1)
    K = env.path.plan_points
    if isinstance(path, paths.SpaceCircle):
        c = np.asarray(env.path.center_mm)
        n = np.asarray(env.path.normal) / np.linalg.norm(env.path.normal)
        np.testing.assert_allclose(np.linalg.norm(tip - c, axis=1), env.path.radius_mm, atol=0.1)
        np.testing.assert_allclose((tip - c) @ n, 0.0, atol=0.1)
        chord = 2 * env.path.radius_mm * np.sin(np.deg2rad(env.path.turn_deg / (K - 1)) / 2)
        np.testing.assert_allclose(np.linalg.norm(np.diff(tip, axis=0), axis=1), chord, atol=0.2)
        # the start is where the start tip projects onto the circle
        t0 = arm.forward(np.deg2rad(env.robot.start_deg)) - c
        t0 = t0 - (t0 @ n) * n
        np.testing.assert_allclose(tip[0], c + env.path.radius_mm * t0 / np.linalg.norm(t0), atol=0.1)
    else:
        s = arc_parameter(env.path, tip)
        np.testing.assert_allclose(s, np.linspace(0, path.length_mm, K), atol=0.1)
    if env.ik.task == "pose":       # the start orientation held at every plan point
        R = arm.orientation(np.deg2rad(q.T))
        np.testing.assert_allclose(R, np.broadcast_to(R[0], R.shape), atol=1e-4)


def test_polyline_geometry_and_time_law():
    p = paths.Polyline(((0.0, 0.0, 0.0), (300.0, 0.0, 0.0), (300.0, 400.0, 0.0)), ramp_mm=50.0,
                       ramp_time_s=0.25, plan_points=8)
    assert p.length_mm == 700.0 and p.dimension == 3
    np.testing.assert_allclose(p.position(p.duration), [300, 400, 0], atol=1e-9)
    corner = p.times_at(300.0)
    assert any(abs(b - corner) < 1e-12 for b in p.breakpoints())
    np.testing.assert_allclose(p.position(corner), [300, 0, 0], atol=1e-9)
    t = np.linspace(0.01, p.duration - 0.01, 300)
    s = 1e-7
    np.testing.assert_allclose(p.velocity(t), (p.position(t + s) - p.position(t - s)) / (2 * s), atol=1e-3 * 400)
    assert p.distance(np.array([150.0, 30.0, 40.0])) == pytest.approx(50.0)
    assert p.distance(np.array([400.0, 500.0, 0.0])) == pytest.approx(math.hypot(100, 100))


def test_space_circle_starts_at_the_projection():
    c = paths.SpaceCircle((0.0, 0.0, 0.0), (0.0, 0.0, 2.0), 10.0, 360.0, 60.0, 0.1, 7, start_tip=(0.0, 5.0, 3.0))
    np.testing.assert_allclose(c.position(0.0), [0.0, 10.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(c.position(c.times_at(90.0)), [-10.0, 0.0, 0.0], atol=1e-9)  # counter-clockwise about z
    assert c.distance(np.array([0.0, 0.0, 0.0])) == pytest.approx(10.0)
    assert c.distance(np.array([13.0, 0.0, 4.0])) == pytest.approx(5.0)


# -- path accuracy ---------------------------------------------------------------------------------

def one_link_problem(q_deg, h=None):
    limits = schema.Limits((100.0,), (100.0,), (1000.0,), 100.0)
    return TimeJerkProblem(np.array([q_deg], dtype=float), limits, alpha=1.0, k_t=1.0)


def test_deviation_is_zero_on_the_circle_the_tip_draws():
    arm = PlanarArm((500.0,))
    circle = paths.CirclePath((0.0, 0.0), 500.0, start_angle_deg=0.0, turn_deg=360.0, ramp_deg=60.0,
                              ramp_time_s=0.3, plan_points=5)
    rng = np.random.default_rng(11)
    prob = one_link_problem([0.0, 50.0, 170.0, 260.0, 355.0])
    for _ in range(3):                                   # whatever the timing
        traj = prob.trajectory(rng.uniform(0.2, 5.0, prob.intervals))
        d = accuracy.path_deviation(traj, arm, circle, rate_hz=500.0)
        assert d.max_mm < 1e-9 and d.rms_mm < 1e-9


def test_deviation_from_a_chord_in_closed_form():
    """One link of length L from angle a to b, the path the chord between its ends: the tip at angle φ
    is L (cos(φ − m) − cos(Δ/2)) from the chord (m the mid angle, Δ = b − a), the worst L (1 − cos(Δ/2))."""
    L, a, b = 800.0, 10.0, 70.0
    arm = PlanarArm((L,))
    ends = [L * np.array([np.cos(np.deg2rad(x)), np.sin(np.deg2rad(x))]) for x in (a, b)]
    chord = paths.Polyline((tuple(ends[0]), tuple(ends[1])), ramp_mm=10.0, ramp_time_s=1.0, plan_points=2)
    prob = one_link_problem([a, b])
    traj = prob.trajectory(np.array([1.0, 2.0, 0.7]))
    d = accuracy.path_deviation(traj, arm, chord, rate_hz=2000.0)
    phi = np.deg2rad(traj(d.times)[:, 0])
    assert phi.min() >= np.deg2rad(a) - 1e-12 and phi.max() <= np.deg2rad(b) + 1e-12   # no overshoot
    half = np.deg2rad(b - a) / 2
    expected = L * (np.cos(phi - np.deg2rad(a) - half) - np.cos(half))
    np.testing.assert_allclose(d.distance_mm, expected, atol=1e-9)
    assert d.max_mm == pytest.approx(L * (1 - np.cos(half)), rel=1e-5)
    assert d.between == (1, 2)


def test_deviation_sees_a_stretch_the_tool_skipped():
    """A path out to B and back to A with plan points at its two ends only (both A): the joints never
    move, the tip stays at A, on the path as a set (distance 0), yet it never went the 100 mm to B."""
    arm = PlanarArm((500.0,))
    back = paths.Polyline(((500.0, 0.0), (500.0, 100.0), (500.0, 0.0)), ramp_mm=10.0, ramp_time_s=1.0,
                          plan_points=2)
    traj = one_link_problem([0.0, 0.0]).trajectory(np.array([0.5, 1.0, 0.5]))
    d = accuracy.path_deviation(traj, arm, back, parameters=back.plan_parameters(), rate_hz=1000.0)
    assert d.distance_mm.max() < 1e-9                      # the nearest-point measure is blind
    assert d.gap_mm.tolist() == pytest.approx([100.0], abs=1e-9)
    assert d.max_mm == pytest.approx(100.0, abs=1e-9) and d.between == (1, 2)


def test_deviation_of_a_trace_that_covers_its_stretch_is_the_distance():
    """Where the tool covers the path, both ways agree with the distance to the path (the chord case):
    the stretch's check adds nothing beyond the sampling of a smooth curve."""
    L, a, b = 800.0, 10.0, 70.0
    arm = PlanarArm((L,))
    ends = [L * np.array([np.cos(np.deg2rad(x)), np.sin(np.deg2rad(x))]) for x in (a, b)]
    chord = paths.Polyline((tuple(ends[0]), tuple(ends[1])), ramp_mm=10.0, ramp_time_s=1.0, plan_points=2)
    traj = one_link_problem([a, b]).trajectory(np.array([1.0, 2.0, 0.7]))
    d = accuracy.path_deviation(traj, arm, chord, parameters=chord.plan_parameters())
    assert d.gap_mm[0] == pytest.approx(d.distance_mm.max(), rel=1e-4)


def test_deviation_of_the_papers_task(env, paper_problem):
    """Table 1's plan points at the paper's K_T = 1 times (Table 2): the tip strays tens of mm."""
    from alcpso.task import paper

    h = paper.table(2)["kt_1"].to_numpy()[: paper_problem.intervals]
    d = accuracy.from_environment(env, paper_problem.trajectory(h))
    assert 30.0 < d.max_mm < 60.0 and 15.0 < d.rms_mm < 30.0
    assert d.max_mm == pytest.approx(d.distance_mm.max()) and d.t_max_s == d.times[np.argmax(d.distance_mm)]


# -- the task files ---------------------------------------------------------------------------------

SMALL = {"k_max": 30, "nu_max": 5}


@pytest.mark.parametrize("name", PROBLEMS)
def test_task_file_solves_feasibly_within_limits_at_1khz(name, capsys):
    needs(name)
    env = environment.load(problem_file(name))
    env = env.with_changes(alcpso=replace(env.alcpso, **SMALL))
    problem = TimeJerkProblem.from_environment(env)
    result = solve(problem, "alcpso", env, seed=1)
    assert result.feasible
    _, s = problem.trajectory(result.h).sample(1000.0)
    lim = env.limits
    for key, bound in (("velocity", lim.velocity_deg_s), ("acceleration", lim.acceleration_deg_s2),
                       ("jerk", lim.jerk_deg_s3)):
        assert np.all(np.abs(s[key]) <= np.asarray(bound) * (1 + 1e-6)), key
    assert result.total_time <= lim.total_time_s
    d = accuracy.from_environment(env, problem.trajectory(result.h))
    assert 0 < d.rms_mm <= d.max_mm < 50.0


@pytest.mark.parametrize("name", PROBLEMS)
def test_task_file_through_the_cli(name, capsys, tmp_path):
    needs(name)
    assert cli.main(["ik", "--env", str(problem_file(name)), "--json"]) == 0
    assert cli.main(["solve", "--env", str(problem_file(name)), "--json", "--seed", "3",
                     "--rrd", str(tmp_path / "run.rrd")]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    r = json.loads(out[-1])
    assert r["feasible"] and set(r["path_deviation_mm"]) == {"max", "rms"}
    assert (tmp_path / "run.rrd").is_file()


def test_problem_files_copy_their_robot():
    for name, source in (("puma560_circle", "puma560"), ("ur5_polyline", "ur5")):
        task = tomllib.loads(problem_file(name).read_text())["robot"]
        rob = tomllib.loads(resources.data("robots", f"{source}.toml").read_text())["robot"]
        if "urdf" in rob:
            rob["urdf"] = "../robots/" + rob["urdf"]
        assert task == rob


def test_spatial_recording_is_3d(tmp_path):
    env = environment.load(problem_file("puma560_circle"))
    env = env.with_changes(alcpso=replace(env.alcpso, **SMALL))
    problem = TimeJerkProblem.from_environment(env)
    from rerun.chunk import RrdReader

    from alcpso import recording

    f = recording.record_solution(tmp_path / "p.rrd", problem, problem.uniform_start(), env, rate_hz=20.0)
    cols = {}
    for chunk in RrdReader(f).stream():
        cols.setdefault(chunk.entity_path, set()).update(chunk.to_record_batch().schema.names)
    assert any("Points3D:positions" in c for c in cols["/arm/tip"])
    assert any("LineStrips3D:strips" in c for c in cols["/arm/links"])
    assert any("LineStrips3D:strips" in c for c in cols["/arm/path"])
    assert "/arm/plan_points" in cols and "/arm/trace" in cols


# -- bad input -----------------------------------------------------------------------------------

PUMA = tomllib.loads((resources.data("robots", "puma560.toml")).read_text())["robot"]


def puma_text(dh=None, path=None, ik_extra="") -> str:
    dh = dh if dh is not None else PUMA["dh"]
    path = path or ('kind = "circle"\ncenter_mm = [700.0, -150.0, 80.0]\nnormal = [1.0, 0.0, 0.0]\n'
                    'radius_mm = 100.0\nturn_deg = 360.0\nramp_deg = 60.0\nramp_time_s = 0.5\nplan_points = 7')
    return (f'[robot]\nmodel = "dh"\ndh = {dh}\nstart_deg = {PUMA["start_deg"]}\n[path]\n{path}\n'
            f'[ik]\ntask = "pose"\n{ik_extra}\n{LIMITS}')


def planar_text(lengths, start, path, ik_extra="") -> str:
    return f"[robot]\nlink_lengths_mm = {lengths}\nstart_deg = {start}\n[path]\n{path}\n[ik]\n{ik_extra}\n{LIMITS}"


def urdf_text(urdf="arm.urdf", tip="tool") -> str:
    return (f'[robot]\nmodel = "urdf"\nurdf = "{urdf}"\nbase_link = "base"\ntip_link = "{tip}"\n'
            f'start_deg = [0, 0, 0]\n[path]\nkind = "line"\nstart_mm = [0, 0, 0]\nend_mm = [1, 0, 0]\n'
            f'ramp_mm = 0.1\nramp_time_s = 1.0\nplan_points = 2\n{LIMITS}')


LINE = 'kind = "line"\nstart_mm = [{a}]\nend_mm = [{b}]\nramp_mm = 50.0\nramp_time_s = 0.5\nplan_points = {k}'

BAD = {
    "dh row": (puma_text(dh=[[0.0, 90.0, 0.0]] + PUMA["dh"][1:]), "dh row 1 has 3 values"),
    # with task = "pose" the null-space row was dropped without a word
    "pose with an additional task": (puma_text(ik_extra="additional_task = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]"),
                                     '[ik] additional_task is a row of task = "position"'),
    "urdf missing": (urdf_text(urdf="nowhere.urdf"), "file not found"),
    "urdf malformed": (urdf_text(urdf="broken.urdf"), "not well-formed XML"),
    "tip link": (urdf_text(tip="flange"), "no link 'flange' (tip_link)"),
    "zero normal": (puma_text(path='center_mm = [700.0, -150.0, 80.0]\nnormal = [0.0, 0.0, 0.0]\nradius_mm = 100.0\n'
                              'turn_deg = 360.0\nramp_deg = 60.0\nramp_time_s = 0.5\nplan_points = 7'),
                    "normal has zero length"),
    "one point": (planar_text([1000.0, 800.0], [0, 10], 'kind = "polyline"\npoints_mm = [[1, 2]]\nramp_mm = 1.0\n'
                              'ramp_time_s = 1.0\nplan_points = 3'), "at least 2 points"),
    "equal points": (planar_text([1000.0, 800.0], [0, 10], 'kind = "polyline"\npoints_mm = [[1, 2], [5, 5], [5, 5]]\n'
                                 'ramp_mm = 1.0\nramp_time_s = 1.0\nplan_points = 3'),
                     "points_mm[1] and points_mm[2] are equal"),
    "out of reach": (planar_text([1000.0, 800.0], [0, 0], LINE.format(a="1800, 0", b="1800, 2000", k=5)),
                     "plan point 5 at (1800.0, 2000.0) mm is 890.7 mm beyond the arm's reach"),
    # links 1000 and 200 cannot bring the tip nearer than 800 mm to the base: a line through it is
    # within reach everywhere by distance, and the IK cannot follow it
    "cannot follow": (planar_text([1000.0, 200.0], [0, 0], LINE.format(a="1200, 0", b="-300, 0", k=5)),
                      "the IK cannot follow the path: the tip is"),
    "zero-length line": (planar_text([1000.0, 800.0], [10, 20], LINE.format(a="1, 1", b="1, 1", k=3)),
                  "start_mm and end_mm are equal"),
    "huge turn": (planar_text([2080.0, 2080.0, 430.0], [30.0, -49.03, -38.27],
                              'center_mm = [3600.0, 0.0]\nradius_mm = 400.0\nstart_angle_deg = 0.0\n'
                              'turn_deg = 3600000.0\nramp_deg = 60.0\nramp_time_s = 0.1\nplan_points = 7',
                              "max_evaluations = 2000"),
                  "the IK gave up after [ik] max_evaluations = 2000"),
    "dimension": (planar_text([1000.0, 800.0], [0, 10], LINE.format(a="1, 1, 1", b="200, 200, 200", k=3)),
                  "[path] is a path in 3D but the planar robot's tip moves in 2D"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_line_and_exit_2(case, tmp_path, capsys):
    text, match = BAD[case]
    if "urdf" in text:
        pytest.importorskip("pinocchio")
    (tmp_path / "broken.urdf").write_text("<robot name='x'><link name='base'></robot>")
    dh_as_urdf(((100.0, 0.0, 0.0, 0.0),) * 3, tmp_path)
    f = write(tmp_path, text)
    code = cli.main(["ik", "--env", str(f)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("alcpso: error:") and err.count("\n") == 1 and "Traceback" not in err
    assert match in err, err


def test_tracking_error_above_the_tolerance_names_where(env, tmp_path, capsys):
    ik_env = env.with_changes(waypoints=schema.Waypoints("ik", None), ik=replace(env.ik, tolerance_mm=1e-4))
    with pytest.raises(InputError) as e:
        waypoints.plan_points(ik_env)
    assert "above [ik] tolerance_mm = 0.0001" in str(e.value)
    assert "% of the path, between plan points" in str(e.value)


def test_start_is_brought_onto_the_path(tmp_path, caplog):
    """A start 50 mm off the line's start: iterated DLS puts the tip on it before integrating, and one line
    says that the approach from start_deg is not planned."""
    text = planar_text([1000.0, 800.0], [10.0, 40.0], LINE.format(a="1200, 700", b="900, 300", k=4))
    env = environment.load(write(tmp_path, text))
    arm, path = waypoints.task_of(env)
    assert np.linalg.norm(arm.forward(np.deg2rad(env.robot.start_deg)) - [1200, 700]) > 40
    with caplog.at_level("WARNING", logger="alcpso"):
        _, q = waypoints.path_plan_points(env)
    np.testing.assert_allclose(arm.forward(np.deg2rad(q.T)), path.plan_positions(), atol=0.1)
    said = [r.getMessage() for r in caplog.records if "approach from start_deg" in r.getMessage()]
    assert len(said) == 1 and "mm from the path's start" in said[0]


MORE_BAD = {
    "unknown model": ('[robot]\nmodel = "scara"\nstart_deg = [0]\n' + LIMITS, "model must be one of"),
    "key of another model": ('[robot]\nmodel = "dh"\nlink_lengths_mm = [1.0]\ndh = [[1, 0, 0, 0]]\nstart_deg = [0]\n'
                             + LIMITS, "unknown key 'link_lengths_mm' for model = \"dh\""),
    "start per joint": ('[robot]\nmodel = "dh"\ndh = [[1, 0, 0, 0], [1, 0, 0, 0]]\nstart_deg = [0]\n' + LIMITS,
                        "start_deg needs 2 values"),
    "normal in the plane": (planar_text([1000.0, 800.0], [0, 10], 'center_mm = [0.0, 0.0]\nnormal = [0, 0, 1]\n'
                                        'radius_mm = 1.0\nturn_deg = 90.0\nramp_deg = 10.0\nramp_time_s = 1.0\n'
                                        'plan_points = 3'), "normal is for a circle in space"),
    "start angle in space": (puma_text(path='center_mm = [700.0, -150.0, 80.0]\nnormal = [1.0, 0.0, 0.0]\n'
                                       'start_angle_deg = 0.0\nradius_mm = 100.0\nturn_deg = 360.0\nramp_deg = 60.0\n'
                                       'ramp_time_s = 0.5\nplan_points = 7'),
                             "start_angle_deg is for a circle in the plane"),
    "unknown path kind": (planar_text([1.0], [0], 'kind = "spline"\nplan_points = 3'), "kind must be one of"),
    "task": (planar_text([1000.0, 800.0], [0, 10], LINE.format(a="1200, 0", b="1000, 0", k=3), 'task = "joint"'),
             '[ik] task must be "position" or "pose"'),
}


@pytest.mark.parametrize("case", sorted(MORE_BAD))
def test_more_bad_keys_are_named(case, tmp_path):
    text, match = MORE_BAD[case]
    with pytest.raises(InputError, match=None) as e:
        environment.load(write(tmp_path, text))
    assert match in str(e.value) and "\n" not in str(e.value)


def test_urdf_without_pinocchio_names_the_extra(tmp_path, monkeypatch, capsys):
    import sys

    dh_as_urdf(((100.0, 0.0, 0.0, 0.0),) * 3, tmp_path)
    text = urdf_text().replace("start_mm = [0, 0, 0]\nend_mm = [1, 0, 0]",
                               "start_mm = [300, 0, 0]\nend_mm = [250, 0, 0]")
    f = write(tmp_path, text)
    monkeypatch.setitem(sys.modules, "pinocchio", None)           # as if the extra were not installed
    assert cli.main(["ik", "--env", str(f)]) == 2
    err = capsys.readouterr().err
    assert 'pip install "alcpso[robots]"' in err and err.count("\n") == 1


def test_long_runs_report_progress(env, monkeypatch):
    monkeypatch.setattr(ik, "_PROGRESS_AFTER_S", 0.0)
    seen = []
    arm, path = waypoints.task_of(env.with_changes(waypoints=schema.Waypoints("ik", None)))
    ik.solve_ik(arm, env.robot.start_deg, path, env.ik, path.plan_times(), progress=seen.append)
    assert seen and all(0.0 <= f <= 1.0 for f in seen) and seen == sorted(seen)


def test_a_closed_path_can_end_in_its_start_configuration(tmp_path):
    """The paper's circle drifts: its last plan point is not its first (eq. 11's additional task). With
    [path] close_in_start the cycle ends where it began, joints and all; an open path is refused."""
    text = resources.data("problems", "circle_13.toml").read_text()
    from alcpso.task import problems

    env = problems.task("circle_13")
    W = waypoints.plan_points(env)
    assert np.abs(W[:, -1] - W[:, 0]).max() > 0.05                     # the drift
    closed_env = environment.load(write(tmp_path, text.replace("[path]\n", "[path]\nclose_in_start = true\n", 1)))
    Wc = waypoints.plan_points(closed_env)
    np.testing.assert_array_equal(Wc[:, -1], Wc[:, 0])
    np.testing.assert_array_equal(Wc[:, :-1], W[:, :-1])
    p = TimeJerkProblem.from_environment(closed_env, k_t=1.0)
    assert solve(p, "sqp", closed_env, seed=1).max_violation <= 1e-7
    half = text.replace("[path]\n", "[path]\nclose_in_start = true\n", 1)
    half = half.replace("turn_deg = 360.0", "turn_deg = 180.0")
    with pytest.raises(InputError, match="close_in_start needs a closed path, and this one ends 800 mm"):
        waypoints.plan_points(environment.load(write(tmp_path, half)))
