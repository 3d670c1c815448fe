"""Robot kinematics, the circle's time law and the IK that produces the paper's Table 1."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from alcpso import schema
from alcpso.models.paths import CirclePath
from alcpso.models.robot import PlanarArm
from alcpso.task import environment, paper
from alcpso.task.ik import solve_ik
from alcpso.task.waypoints import plan_points


@pytest.fixture(scope="module")
def env():
    return environment.load()


@pytest.fixture(scope="module")
def arm(env):
    return PlanarArm.from_environment(env.robot)


@pytest.fixture(scope="module")
def path(env):
    return CirclePath.from_environment(env.path)


def exact_start(arm, q_deg, target):
    """The configuration nearest to q_deg that puts the tip exactly on target (Gauss-Newton)."""
    q = np.deg2rad(np.asarray(q_deg, dtype=float))
    for _ in range(8):
        J = arm.jacobian(q)
        q = q + J.T @ np.linalg.solve(J @ J.T, np.asarray(target) - arm.forward(q))
    return np.rad2deg(q)


# -- robot --------------------------------------------------------------------------------------

def test_start_configuration_puts_tip_at_4000_0(env, arm):
    # The paper's start angles are rounded to 0.01 deg (~0.7 mm at 4 m reach), hence 0.1 mm.
    np.testing.assert_allclose(arm.forward(np.deg2rad(env.robot.start_deg)), [4000.0, 0.0], atol=0.1)


def test_two_link_closed_form():
    arm = PlanarArm((3.0, 2.0))
    q = np.deg2rad([[90.0, -90.0], [0.0, 0.0], [30.0, 60.0]])
    expected = [[2.0, 3.0], [5.0, 0.0],
                [3 * np.cos(np.pi / 6), 3 * np.sin(np.pi / 6) + 2.0]]
    np.testing.assert_allclose(arm.forward(q), expected, atol=1e-12)
    np.testing.assert_allclose(arm.joint_positions(q[0]), [[0, 0], [0, 3], [2, 3]], atol=1e-12)
    # the analytic 2-link Jacobian
    q1, q2 = q[2]
    J = [[-3 * np.sin(q1) - 2 * np.sin(q1 + q2), -2 * np.sin(q1 + q2)],
         [3 * np.cos(q1) + 2 * np.cos(q1 + q2), 2 * np.cos(q1 + q2)]]
    np.testing.assert_allclose(arm.jacobian(q[2]), J, atol=1e-12)


def test_jacobian_matches_central_differences_five_links():
    rng = np.random.default_rng(5)
    arm = PlanarArm((1.3, 0.7, 2.1, 0.4, 1.0))
    q = rng.uniform(-np.pi, np.pi, size=(4, 6, 5))
    J = arm.jacobian(q)
    assert J.shape == (4, 6, 2, 5)
    step = 1e-6
    fd = np.stack([(arm.forward(q + step * np.eye(5)[k]) - arm.forward(q - step * np.eye(5)[k])) / (2 * step)
                   for k in range(5)], axis=-1)
    np.testing.assert_allclose(J, fd, atol=1e-8)


def test_joint_positions_end_at_forward_and_keep_link_lengths():
    rng = np.random.default_rng(1)
    arm = PlanarArm((2080.0, 2080.0, 430.0))
    q = rng.uniform(-np.pi, np.pi, size=(10, 3))
    P = arm.joint_positions(q)
    assert P.shape == (10, 4, 2)
    np.testing.assert_allclose(P[:, 0], 0.0)
    np.testing.assert_allclose(P[:, -1], arm.forward(q), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(np.diff(P, axis=1), axis=-1),
                               np.broadcast_to(arm.link_lengths_mm, (10, 3)))


def test_wrong_number_of_angles_is_refused(arm):
    with pytest.raises(ValueError, match="last dimension 3"):
        arm.forward(np.zeros(2))


# -- the circle and its time law ----------------------------------------------------------------

def test_time_law_of_the_paper(path):
    assert path.acceleration == pytest.approx(12000.0)      # 120 / 0.1^2 deg/s^2
    assert path.cruise_rate == pytest.approx(1200.0)
    assert path.duration == pytest.approx(0.4)
    np.testing.assert_allclose(path.plan_times(), [0, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4], atol=1e-15)
    np.testing.assert_allclose(path.angle(path.plan_times()), np.arange(0, 361, 60), atol=1e-9)


def test_angle_is_continuous_monotone_and_ends_at_turn(path):
    t = np.linspace(-0.05, 0.45, 50001)
    a = path.angle(t)
    dt = t[1] - t[0]
    assert np.all(np.diff(a) >= 0)
    assert np.max(np.diff(a)) <= path.cruise_rate * dt * (1 + 1e-9)   # no jump anywhere
    for b in path.breakpoints():
        assert path.angle(b - 1e-12) == pytest.approx(path.angle(b + 1e-12), abs=1e-6)
    assert path.angle(0.0) == 0.0 and path.angle(path.duration) == pytest.approx(360.0, abs=1e-12)
    assert path.angle(1.0) == pytest.approx(360.0)
    assert path.angle_rate(0.0) == 0.0 and path.angle_rate(path.duration) == pytest.approx(0.0, abs=1e-9)


def test_rates_are_the_derivatives(path):
    t = np.linspace(0.003, 0.397, 200)
    s = 1e-7
    np.testing.assert_allclose(path.angle_rate(t), (path.angle(t + s) - path.angle(t - s)) / (2 * s),
                               rtol=1e-5, atol=1e-3)
    np.testing.assert_allclose(path.velocity(t), (path.position(t + s) - path.position(t - s)) / (2 * s),
                               rtol=1e-5, atol=1e-2)
    np.testing.assert_allclose(path.position(0.0), [4000.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(path.position(0.2), [3200.0, 0.0], atol=1e-9)   # half-way round
    np.testing.assert_allclose(np.linalg.norm(path.position(t) - path.center_mm, axis=-1), 400.0)


def test_plan_times_invert_an_asymmetric_law():
    p = CirclePath((0.0, 0.0), 1.0, start_angle_deg=90.0, turn_deg=200.0, ramp_deg=30.0,
                   ramp_time_s=0.5, plan_points=9)
    t = p.plan_times()
    assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(p.duration)
    np.testing.assert_allclose(p.angle(t), np.linspace(0, 200, 9), atol=1e-9)
    np.testing.assert_allclose(p.position(0.0), [0.0, 1.0], atol=1e-12)   # starts at the polar angle 90


# -- inverse kinematics -------------------------------------------------------------------------

def test_ik_tracks_the_circle(env, arm, path):
    t = np.linspace(0.0, path.duration, 401)
    # From the paper's rounded start the tip begins 0.07 mm off; K = 1/s leaves it to fade slowly.
    q = solve_ik(arm, env.robot.start_deg, path, env.ik, t)
    err = np.linalg.norm(arm.forward(np.deg2rad(q)) - path.position(t), axis=-1)
    assert err.max() < 0.1 and err[-1] < err[0]
    # From an exact start the damping is the only error source (measured 0.6 micrometres).
    q0 = exact_start(arm, env.robot.start_deg, [4000.0, 0.0])
    q = solve_ik(arm, q0, path, env.ik, t)
    err = np.linalg.norm(arm.forward(np.deg2rad(q)) - path.position(t), axis=-1)
    assert err.max() < 5e-3
    # The damping weighs on the additional task (1 rad against ~4000 mm/rad rows), so Phi = q1 + q2
    # is far from held mid-way (Table 1: -32.2 deg at point 5 against -19.0 at the start); the
    # feedback brings it nearly back by the end.
    phi = q[:, 0] + q[:, 1]
    assert 5.0 < np.abs(phi - phi[0]).max() < 30.0
    assert abs(phi[-1] - phi[0]) < 0.5


def test_ik_answers_in_the_order_asked(env, arm, path):
    t = np.array([0.4, 0.0, 0.27, 0.1, 0.05])
    q = solve_ik(arm, env.robot.start_deg, path, env.ik, t)
    q_sorted = solve_ik(arm, env.robot.start_deg, path, env.ik, np.sort(t))
    np.testing.assert_allclose(q, q_sorted[np.argsort(np.argsort(t))], atol=1e-9)
    np.testing.assert_allclose(q[1], env.robot.start_deg)


def test_ik_reproduces_table_1(env):
    ik_env = env.with_changes(waypoints=schema.Waypoints("ik", None))
    ours = plan_points(ik_env)
    table = paper.table(1).to_numpy()
    assert ours.shape == table.shape == (3, 7)
    assert np.abs(ours - table).max() < 0.3          # measured 0.038, 0.073, 0.248 deg per joint
    # the closed circle does not close in joint space, in the paper's direction and about its size
    drift, paper_drift = ours[:, -1] - ours[:, 0], table[:, -1] - table[:, 0]
    assert np.all(np.sign(drift) == np.sign(paper_drift))
    assert np.abs(drift - paper_drift).max() < 0.25


def test_ik_tolerances_do_not_matter_at_table_precision(env, arm, path):
    loose = replace(env.ik, rtol=1e-6, atol=1e-8)
    t = path.plan_times()
    a = solve_ik(arm, env.robot.start_deg, path, env.ik, t)
    b = solve_ik(arm, env.robot.start_deg, path, loose, t)
    assert np.abs(a - b).max() < 1e-3


def test_plan_points_from_the_table_are_the_environment_rows(env):
    pts = plan_points(env)
    assert env.waypoints.source == "table"
    np.testing.assert_array_equal(pts, np.asarray(env.waypoints.joints_deg))
    np.testing.assert_array_equal(pts, paper.table(1).to_numpy())


# -- the paper's tables -------------------------------------------------------------------------

@pytest.mark.parametrize("n", [2, 3])
def test_paper_h_columns_sum_to_their_printed_totals(n):
    df = paper.table(n)
    h = df.loc[[f"h{i}" for i in range(1, 9)]]
    np.testing.assert_allclose(h.sum(), df.loc["sum_h"], atol=3e-4)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_paper_objectives_follow_eq_1(n):
    df = paper.table(n)
    for col in df.columns.drop("initial", errors="ignore"):
        k_t = float(col.removeprefix("kt_"))
        f = k_t * 3 * df.loc["sum_h", col] + 100 * (1 - k_t) * df.loc["jerk_integral", col]
        assert f == pytest.approx(df.loc["objective", col], abs=100 * (1 - k_t) * 5e-5 + 3e-3), col


def test_paper_table_number_is_checked():
    with pytest.raises(ValueError, match="tables 1, 2, 3, 4"):
        paper.table(5)


@pytest.mark.parametrize("name", ["ur5_polyline", "panda_rectangle", "puma560_circle", "planar4_line"])
def test_the_iks_one_pass_kinematics_and_target_are_the_separate_calls(name):
    """The IK's right-hand side takes the arm's tip, orientation and both Jacobians from one pass
    (``kinematics``) and the path's point and velocity from one piece (``target``): the same values as
    the separate vectorised calls, at random configurations and times (corners, ramps and ends included)."""
    from alcpso.task import problems, waypoints

    env = problems.task(name)
    if env.robot.model == "urdf":
        pytest.importorskip("pinocchio")
    arm, path = waypoints.task_of(env)
    rng = np.random.default_rng(3)
    for q in rng.uniform(-np.pi, np.pi, (20, arm.joints)):
        x, R, Jp, Ja = arm.kinematics(q)
        np.testing.assert_allclose(x, arm.forward(q), rtol=0, atol=1e-9)
        np.testing.assert_allclose(R, arm.orientation(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(Jp, arm.jacobian(q), rtol=0, atol=1e-9)
        np.testing.assert_allclose(Ja, arm.angular_jacobian(q), rtol=0, atol=1e-12)
    corners = path.times_at(path.corners()) if path.corners().size else np.zeros(0)
    times = np.concatenate([rng.uniform(-0.5, path.duration + 0.5, 200), path.plan_times(), corners,
                            path.breakpoints(), [0.0, path.duration]])
    for t in times:
        x_d, v_d = path.target(t)
        np.testing.assert_allclose(x_d, path.position(t), rtol=0, atol=1e-9)
        np.testing.assert_allclose(v_d, path.velocity(t), rtol=0, atol=1e-9)


def test_the_orientation_error_is_half_the_sum_of_the_column_cross_products():
    """½ Σ r_i × r_d,i, written as ½ vee(R_d Rᵀ − R R_dᵀ): the same vector, checked on random rotations."""
    from scipy.spatial.transform import Rotation

    from alcpso.task.ik import _orientation_error

    for R, R_d in zip(Rotation.random(20, random_state=1).as_matrix(), Rotation.random(20, random_state=2).as_matrix()):
        np.testing.assert_allclose(_orientation_error(R_d, R), 0.5 * np.cross(R.T, R_d.T).sum(axis=0), atol=1e-15)


@pytest.mark.parametrize("edit", [
    lambda s: s,
    lambda s: s.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 -1"/>', 1),          # RevoluteUnaligned
    lambda s: s.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0.6 0.8"/>', 2),       # a tilted axis
    lambda s: s.replace('type="revolute"', 'type="continuous"', 2),                 # unbounded (cos, sin)
])
def test_the_batched_chain_product_is_pinocchios_one_configuration_at_a_time(edit, tmp_path):
    """Many configurations (the 1 kHz deviation) go through a chain product on whole arrays, one
    (the IK's step) through Pinocchio: the same tip and orientation, whatever the joint kind."""
    pytest.importorskip("pinocchio")
    from alcpso.base import resources
    from alcpso.models.urdf_arm import URDFArm

    (tmp_path / "arm.urdf").write_text(edit(resources.data("robots", "ur5.urdf").read_text()))
    arm = URDFArm(tmp_path / "arm.urdf", "base_link", "tool0")
    Q = np.random.default_rng(5).uniform(-3.0, 3.0, (300, arm.joints))
    assert arm._chain_plan() is not None
    np.testing.assert_allclose(arm.forward(Q), [arm.forward(q) for q in Q], rtol=0, atol=1e-9)
    np.testing.assert_allclose(arm.orientation(Q), [arm.orientation(q) for q in Q], rtol=0, atol=1e-12)
    np.testing.assert_allclose(arm.forward(Q.reshape(3, 100, -1)), arm.forward(Q).reshape(3, 100, 3), atol=0)
