"""The virtual-knot spline against scipy's CubicSpline, a closed form, and the paper's initial trajectory."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from alcpso.models import spline
from alcpso.schema import Limits
from alcpso.task.problem import TimeJerkProblem


def paper_rows(env):
    return np.array(env.waypoints.joints_deg)


@pytest.mark.parametrize("seed", range(4))
def test_matches_scipy_clamped_spline_through_all_knots(env, seed):
    rng = np.random.default_rng(seed)
    W = paper_rows(env)
    H = rng.uniform(0.05, 20.0, size=(6, 8))          # includes strongly uneven intervals
    k = spline.solve(H, W)
    for p in range(H.shape[0]):
        cs = CubicSpline(k.t[p], k.q[p].T, bc_type=((1, np.zeros(3)), (1, np.zeros(3))))
        t = np.linspace(0.0, k.t[p, -1], 997)
        traj = TimeJerkProblem(W, _loose(3), 100.0, 0.5).trajectory(H[p])
        for order in range(4):
            ref = cs(t, order)
            assert np.allclose(traj(t, order), ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())
        # zero velocity and acceleration at both ends
        assert np.allclose(cs(k.t[p][[0, -1]], 1), 0.0, atol=1e-9)
        assert np.allclose(cs(k.t[p][[0, -1]], 2), 0.0, atol=1e-9)


def test_plan_points_are_interpolated_and_virtual_knots_follow_boundary_conditions(env):
    W = paper_rows(env)
    H = np.array([[0.3, 4.8, 5.2, 3.3, 5.1, 5.2, 3.9, 0.3], [7.5] * 8])
    k = spline.solve(H, W)
    plan = [0, 2, 3, 4, 5, 6, 8]
    assert np.array_equal(k.q[:, :, plan], np.broadcast_to(W, (2, 3, 7)))
    # zero end velocity with zero end acceleration puts the virtual knot at q_0 + M_1 h_0^2 / 6
    h0, hn = H[:, 0, None], H[:, -1, None]
    assert np.allclose(k.q[:, :, 1], W[:, 0] + k.M[:, :, 1] * h0 ** 2 / 6)
    assert np.allclose(k.q[:, :, 7], W[:, -1] + k.M[:, :, 7] * hn ** 2 / 6)
    assert np.all(k.M[:, :, 0] == 0) and np.all(k.M[:, :, -1] == 0)


def test_closed_form_two_plan_points_equal_intervals():
    """q: 0 -> D over three equal intervals h: M_1 = D/h^2 = -M_2, virtual knots at D/6 and 5D/6,
    peak velocity 3D/(4h) at mid-time, jerk integral 6 D^2 / h^5."""
    D, h = 12.0, 1.7
    prob = TimeJerkProblem(np.array([[0.0, D]]), _loose(1), alpha=1.0, k_t=0.0)
    k = prob.knots([h, h, h])
    assert np.allclose(k.M[0, 0], [0, D / h ** 2, -D / h ** 2, 0])
    assert np.allclose(k.q[0, 0], [0, D / 6, 5 * D / 6, D])
    e = prob.evaluate([h, h, h])
    assert e.jerk_integral[0] == pytest.approx(6 * D ** 2 / h ** 5, rel=1e-12)
    assert e.g[0, 0] + 100 == pytest.approx(3 * D / (4 * h), rel=1e-12)   # velocity, limit 100
    assert e.g[0, 1] + 100 == pytest.approx(D / h ** 2, rel=1e-12)         # acceleration
    assert e.g[0, 2] + 100 == pytest.approx(2 * D / h ** 3, rel=1e-12)     # jerk, middle interval
    traj = prob.trajectory([h, h, h])
    assert traj(1.5 * h, 1)[0] == pytest.approx(3 * D / (4 * h), rel=1e-12)


def test_initial_trajectory_jerk_integral_matches_paper(env):
    k = spline.solve(np.full((1, 8), 7.5), paper_rows(env))
    assert k.jerk_integral[0] == pytest.approx(0.1120, abs=5e-5)   # paper, Table 2 "Initial": 0.1119
    assert k.t[0, -1] == 60.0


def test_wrong_number_of_intervals_is_rejected(env):
    with pytest.raises(ValueError, match="9 intervals"):
        spline.solve(np.ones((1, 7)), np.zeros((2, 8)))


def _loose(joints):
    return Limits((100.0,) * joints, (100.0,) * joints, (100.0,) * joints, 1e6)


def test_velocity_bounds_are_the_knot_velocities(env, rng):
    H = rng.uniform(0.5, 10.0, size=(3, 8))
    k = spline.solve(H, np.array(env.waypoints.joints_deg))
    v0, v1 = k.velocity_bounds()
    for p in range(3):
        cs = CubicSpline(k.t[p], k.q[p].T, bc_type=((1, np.zeros(3)), (1, np.zeros(3))))
        v = cs(k.t[p], 1).T
        assert np.allclose(v0[p], v[:, :-1], atol=1e-10) and np.allclose(v1[p], v[:, 1:], atol=1e-10)


def test_a_joint_at_rest_has_zero_maxima_and_no_nan():
    """M_i = M_{i+1} = 0 everywhere: the interior velocity peak s* = h M_i / (M_i - M_{i+1}) is 0/0."""
    k = spline.solve(np.array([[1.0, 2.0, 3.0, 4.0, 5.0]]), np.array([[10.0, 10.0, 10.0, 10.0], [0.0, 5.0, -5.0, 0.0]]))
    v, a, j, integral = k.extrema()
    assert (v[0, 0], a[0, 0], j[0, 0]) == (0.0, 0.0, 0.0)
    assert np.all(np.isfinite(v)) and v[0, 1] > 0 and np.isfinite(integral[0])
