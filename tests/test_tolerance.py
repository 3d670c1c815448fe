"""The path within a tolerance (alcpso.solvers.tolerance, [path] deviation_mm, solve --deviation-mm), checked by a
forward kinematics and a spline written here, independently of alcpso.task.accuracy and alcpso.models.robot."""

import json
import re

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from alcpso.base.errors import InputError
from alcpso.models import paths
from alcpso.solvers import tolerance
from alcpso.task import accuracy, environment
from tests.conftest import MINIMAL, write

ROOT = "data/problems"
CIRCLE = f"{ROOT}/circle_13.toml"
PUMA = f"{ROOT}/puma560_circle.toml"


def dense_joints(traj, rate_hz=1000.0):
    """The solved spline rebuilt by scipy from its knots (clamped: at rest at both ends), at rate_hz."""
    t = np.append(np.arange(0.0, traj.duration, 1.0 / rate_hz), traj.duration)
    knots_q = np.asarray(traj.knot_positions)
    knots_q = knots_q if knots_q.shape[0] == len(traj.knot_times) else knots_q.T
    return t, CubicSpline(traj.knot_times, knots_q, bc_type="clamped", axis=0)(t)


def planar_tip(q_deg, links):
    c = np.cumsum(np.deg2rad(q_deg), axis=-1)
    return np.stack([(links * np.cos(c)).sum(-1), (links * np.sin(c)).sum(-1)], axis=-1)


def dh_frames(q_deg, dh):
    """Standard DH (a, alpha, d, theta offset), written out: the tool frame (T, 4, 4)."""
    q = np.deg2rad(q_deg)
    T = np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4)).copy()
    for j, (a, al, d, off) in enumerate(dh):
        th = q[..., j] + np.deg2rad(off)
        ca, sa = np.cos(np.deg2rad(al)), np.sin(np.deg2rad(al))
        ct, st = np.cos(th), np.sin(th)
        A = np.zeros(q.shape[:-1] + (4, 4))
        A[..., 0, :] = np.stack([ct, -st * ca, st * sa, a * ct], -1)
        A[..., 1, :] = np.stack([st, ct * ca, -ct * sa, a * st], -1)
        A[..., 2, 1], A[..., 2, 2], A[..., 2, 3], A[..., 3, 3] = sa, ca, d, 1.0
        T = T @ A
    return T


def test_a_path_out_and_back_is_refined_until_the_tool_reaches_its_corner(tmp_path):
    """Four plan points on a path out to B and back: points 2 and 3 are one place, so the tool turns
    back 50 mm short of B while staying on the line. The refinement must see that and add plan points
    until the tool, checked here by its own kinematics at 1 kHz, comes within D of the corner."""
    links, start = np.array([400.0, 300.0]), [20.0, 60.0]
    a = planar_tip(np.array(start), links)
    b = a - 100.0
    env = environment.load(write(tmp_path, f"""
        [robot]
        model = "planar"
        link_lengths_mm = [400.0, 300.0]
        start_deg = {start}
        [path]
        kind = "polyline"
        points_mm = [{a.tolist()}, {b.tolist()}, {a.tolist()}]
        ramp_mm = 20.0
        ramp_time_s = 0.5
        plan_points = 4
        deviation_mm = 1.0
        max_plan_points = 60
        [ik]
        task = "position"
        [waypoints]
        source = "ik"
        [limits]
        velocity_deg_s = 30.0
        acceleration_deg_s2 = 60.0
        jerk_deg_s3 = 200.0
        total_time_s = 60.0
        [objective]
        alpha = 100.0
        k_t = [1.0]
        """))
    r = tolerance.refine(env, k_t=1.0, progress=None)
    assert r.rounds[0].max_mm > 20.0                     # round 1 skipped most of the way to B
    assert r.met and r.result.feasible and r.plan_points > 4
    _, q = dense_joints(r.problem.trajectory(r.result.h))
    tip = planar_tip(q, links)
    assert np.linalg.norm(tip - b, axis=1).min() <= 1.0


def test_paper_circle_meets_d_by_an_independent_check():
    env = environment.with_deviation(environment.load(CIRCLE, overrides={"path": {"plan_points": 7}}), 1.0)
    r = tolerance.refine(env, k_t=0.5, progress=None)
    assert r.met and r.plan_points > 7 and r.result.feasible
    t, q = dense_joints(r.problem.trajectory(r.result.h))
    tip = planar_tip(q, np.array(env.robot.link_lengths_mm))
    dist = np.abs(np.linalg.norm(tip - np.array(env.path.center_mm), axis=1) - env.path.radius_mm)
    assert dist.max() <= 1.0
    assert dist.max() <= r.deviation.max_mm + 1e-6          # the two-way check adds, never takes away
    assert dist.max() == pytest.approx(r.deviation.max_mm, rel=1e-3)
    # the rounds: the first uniform at 7 plan points and over D, the last within it
    assert r.rounds[0].plan_points == 7 and r.rounds[0].max_mm > 1.0 and r.rounds[-1].max_mm <= 1.0
    assert r.plan_times_s.size == r.plan_points and r.parameters[0] == 0 and r.parameters[-1] == 360


def test_puma_circle_and_orientation_by_an_independent_check():
    env = environment.load(PUMA, overrides={"path": {"orientation_deviation_deg": 0.5}})
    env = environment.with_deviation(env, 0.3)
    r = tolerance.refine(env, k_t=1.0, progress=None)
    assert r.met
    t, q = dense_joints(r.problem.trajectory(r.result.h))
    F = dh_frames(q, env.robot.dh)
    n = np.array(env.path.normal) / np.linalg.norm(env.path.normal)
    rel = F[:, :3, 3] - np.array(env.path.center_mm)
    axial = rel @ n
    radial = np.linalg.norm(rel - axial[:, None] * n, axis=1)
    dist = np.hypot(radial - env.path.radius_mm, axial)
    assert dist.max() <= 0.3
    held = dh_frames(r.problem.waypoints[:, 0][None, :], env.robot.dh)[0, :3, :3]
    angle = np.rad2deg(Rotation.from_matrix(F[:, :3, :3] @ held.T).magnitude())
    assert angle.max() <= 0.5 and angle.max() == pytest.approx(r.orientation.max_deg, abs=1e-6)


def test_adaptive_needs_fewer_plan_points_than_uniform():
    env = environment.with_deviation(environment.load(CIRCLE, overrides={"path": {"plan_points": 7}}), 0.3)
    a = tolerance.refine(env, k_t=0.5, progress=None)
    u = tolerance.refine(env, k_t=0.5, placement="uniform", progress=None)
    assert a.met and u.met and a.plan_points < u.plan_points
    assert np.allclose(np.diff(u.parameters), np.diff(u.parameters)[0])


def test_warm_start_of_the_same_plan_is_the_same_h():
    h = np.array([0.5, 1.0, 2.0, 3.0, 1.5, 0.7])
    u = np.array([0.0, 10.0, 30.0, 35.0, 50.0])
    assert np.allclose(tolerance.warm_start(h, u, u), h)
    finer = np.sort(np.append(u, [20.0, 40.0]))
    w = tolerance.warm_start(h, u, finer)
    assert w.size == finer.size + 1 and w.sum() == pytest.approx(h.sum())


def test_split_puts_points_where_the_error_is_and_keeps_the_budget():
    u = np.linspace(0.0, 4.0, 5)
    excess = np.array([0.5, 20.0, 3.0, 0.9])
    m = tolerance.pieces(excess)
    assert m[0] == m[3] == 1 and m[1] >= m[2] >= 2
    new = tolerance.split(u, m, 100, excess)
    assert set(u) <= set(new) and np.all((new[~np.isin(new, u)] > 1) & (new[~np.isin(new, u)] < 3))
    assert tolerance.split(u, m, 1, excess).tolist() == [0.0, 1.0, 1.5, 2.0, 3.0, 4.0]


def test_blended_corner_geometry():
    r = 20.0
    pl = paths.Polyline(((0, 0), (100, 0), (100, 100), (0, 100)), 10, 1, 5, r)
    assert pl.length_mm == pytest.approx(300 - 4 * r + np.pi * r)
    s = np.linspace(0, pl.length_mm, 5001)
    x = pl.point(s)
    assert pl.distance(x).max() < 1e-6
    assert np.allclose(np.linalg.norm(pl.tangent(s), axis=1), 1.0)
    assert np.allclose(np.gradient(x, s, axis=0)[1:-1], pl.tangent(s)[1:-1], atol=1e-3)
    assert paths.corner_offsets(pl.points_mm, r) == pytest.approx([r * (np.sqrt(2) - 1)] * 2)
    assert pl.distance(np.array([[100.0, 0.0]]))[0] == pytest.approx(r * (np.sqrt(2) - 1))
    with pytest.raises(ValueError, match="does not fit"):
        paths.Polyline(((0, 0), (100, 0), (100, 30)), 10, 1, 5, 40.0)


def test_blended_polyline_meets_d(tmp_path):
    text = open(CIRCLE).read().split("[path]")[0] + """
[path]
kind = "polyline"
points_mm = [[4000.0, 0.0], [3800.0, 300.0], [3400.0, 300.0]]
corner_radius_mm = 60.0
ramp_mm = 50.0
ramp_time_s = 0.2
plan_points = 5
deviation_mm = 0.5
[waypoints]
source = "ik"
[limits]
velocity_deg_s = 3.0
acceleration_deg_s2 = 3.0
jerk_deg_s3 = 5.0
total_time_s = 60.0
[objective]
alpha = 100.0
k_t = [0.5]
"""
    env = environment.load(write(tmp_path, text))
    r = tolerance.refine(env, progress=None)
    assert r.met
    _, q = dense_joints(r.problem.trajectory(r.result.h))
    curve = paths.from_environment(env.path)
    assert curve.distance(planar_tip(q, np.array(env.robot.link_lengths_mm))).max() <= 0.5


def test_rotation_angle_against_scipy(rng):
    A = Rotation.random(50, random_state=1).as_matrix()
    B = Rotation.random(50, random_state=2).as_matrix()
    ref = np.rad2deg((Rotation.from_matrix(A) * Rotation.from_matrix(B).inv()).magnitude())
    assert np.allclose(accuracy.rotation_angle_deg(A, B), ref, atol=1e-9)
    assert accuracy.rotation_angle_deg(np.array([[np.pi - 0.1]]), np.array([[-np.pi + 0.1]]))[0] == \
        pytest.approx(np.rad2deg(0.2))


def test_solve_json_and_csv_on_the_final_plan(cli, tmp_path):
    out = tmp_path / "t.csv"
    code, stdout, err = cli("solve", "--env", CIRCLE, "--deviation-mm", "1", "--kt", "0.5", "--json", "--csv", out)
    assert code == 0, err
    d = json.loads(stdout)
    assert d["plan_points"] == len(d["plan_times_s"]) == len(d["h"]) - 1
    assert d["path_deviation_mm"]["max"] <= 1.0 and d["deviation_met"]
    assert d["refinement"][-1]["plan_points"] == d["plan_points"]
    assert {"plan_points", "max_deviation_mm", "total_time_s", "wall_s"} <= set(d["refinement"][0])
    assert "alcpso tolerance:" in err
    t = np.loadtxt(out, delimiter=",", skiprows=1)[:, 0]
    assert t[-1] == pytest.approx(d["total_time"])


def test_budget_reached_exits_3_naming_the_worst_place(cli, tmp_path):
    text = open(CIRCLE).read().replace("plan_points = 13", "plan_points = 7\nmax_plan_points = 9\ndeviation_mm = 0.1")
    code, out, err = cli("solve", "--env", write(tmp_path, text))
    assert code == 3
    assert re.search(r"deviation_mm = 0.1 not met within \[path\] max_plan_points = 9: the tool strays [\d.]+ mm "
                     r"from the path at t = [\d.]+ s, between plan points \d+ and \d+ of 9", err), err


@pytest.mark.parametrize("extra, flag, match", [
    ("", ["--deviation-mm", "0"], "--deviation-mm must be a number in (0, 1e+12] mm, got 0.0"),
    ("", ["--deviation-mm", "-1"], "--deviation-mm must be a number in (0, 1e+12] mm"),
    ("", ["--deviation-mm", "nan"], "--deviation-mm must be a number in (0, 1e+12] mm, got nan"),
    ("", ["--deviation-mm", "inf"], "--deviation-mm must be a number in (0, 1e+12] mm, got inf"),
    ("", ["--deviation-mm", "1e300"], "--deviation-mm must be a number in (0, 1e+12] mm, got 1e+300"),
    ("max_plan_points = 50\n", [], "[path] max_plan_points is the budget of the refinement"),
    ("", ["--deviation-mm", "0.01"], "--deviation-mm = 0.01 mm cannot be met: it is below [ik] tolerance_mm = 0.1"),
    ("deviation_mm = 0.05\n", [], "[path] deviation_mm = 0.05 mm cannot be met"),
    ("deviation_mm = nan\n", [], "[path] deviation_mm must be finite"),
    ("deviation_mm = -1.0\n", [], "[path] deviation_mm must be > 0"),
    ("deviation_mm = 1.0\nmax_plan_points = 5\n", [], "max_plan_points (5) must be at least plan_points (13)"),
    ("deviation_mm = 1.0\nmax_plan_points = 5000\n", [], "max_plan_points must be at most 999"),
    ("max_plan_points = 5\n", ["--deviation-mm", "1"], "max_plan_points (5) must be at least plan_points (13)"),
    ("orientation_deviation_deg = 1.0\n", [], "needs [ik] task = \"pose\""),
])
def test_bad_tolerance_input(cli, tmp_path, extra, flag, match):
    f = write(tmp_path, open(CIRCLE).read().replace("plan_points = 13\n", "plan_points = 13\n" + extra))
    out = tmp_path / "out.csv"
    code, stdout, err = cli("solve", "--env", f, *flag, "--csv", out)
    assert code == 2 and match in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


def test_an_orientation_tolerance_below_the_iks_own_is_refused_in_the_first_round(cli, tmp_path):
    """The IK holds the orientation at its plan points only to its accuracy: no plan point added can
    lower that floor, so a tolerance below it is one line at once (it ran 39 s of rounds to exit 3)."""
    text = open(PUMA).read().replace("plan_points =", "orientation_deviation_deg = 1e-9\nplan_points =", 1)
    f = write(tmp_path, text)
    code, _, err = cli("solve", "--env", f)
    assert code == 2 and "orientation_deviation_deg = 1e-09 cannot be met: the IK's own plan point" in err, err
    assert "alcpso tolerance:" not in err                   # refused before the first solve


def test_too_many_plan_points_to_refine_from_names_plan_points(cli, tmp_path):
    f = write(tmp_path, open(CIRCLE).read().replace("plan_points = 13\n", "plan_points = 1000\ndeviation_mm = 1.0\n"))
    code, _, err = cli("solve", "--env", f)
    assert code == 2 and "[path] plan_points must be at most 999 for a refinement to start from" in err, err


def test_deviation_with_a_table_or_without_a_robot(cli, tmp_path):
    code, _, err = cli("solve", "--deviation-mm", "1")       # the paper's Table 1: no path to refine along
    assert code == 2 and 'needs [waypoints] source = "ik"' in err and len(err.strip().splitlines()) == 1
    code, _, err = cli("solve", "--env", write(tmp_path, MINIMAL), "--deviation-mm", "1")
    assert code == 2 and "--deviation-mm needs a task with [robot] and [path]" in err
    with pytest.raises(InputError, match="deviation_mm needs a task"):
        environment.with_deviation(environment.load(write(tmp_path, MINIMAL)), 1.0)


def test_pose_task_reports_orientation_without_refining(cli):
    code, stdout, err = cli("solve", "--env", PUMA, "--json")
    assert code == 0, err
    d = json.loads(stdout)
    assert 0 <= d["orientation_deviation_deg"]["rms"] <= d["orientation_deviation_deg"]["max"] < 1.0
    assert "plan_points" not in d and "refinement" not in d


def test_deviation_key_with_a_table_in_the_file(cli, tmp_path):
    from alcpso.base import resources

    text = resources.default_environment().read_text()
    text = text.replace("plan_points = 7", "plan_points = 7\ndeviation_mm = 1.0", 1)
    out = tmp_path / "t.csv"
    code, _, err = cli("solve", "--env", write(tmp_path, text), "--csv", out)
    assert code == 2 and '[path] deviation_mm needs [waypoints] source = "ik"' in err and not out.exists(), err
