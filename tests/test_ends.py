"""Start and end states: a plan that starts from a moving robot (or ends at speed) has exactly the given
velocity and acceleration there, holds every limit, on every solver path; the spline equals scipy's clamped
CubicSpline through the same knots."""

from dataclasses import replace

import numpy as np
import pytest
from scipy import sparse
from scipy.interpolate import CubicSpline

from alcpso.base import resources
from alcpso.base.errors import InputError
from alcpso.models import spline
from alcpso.models.samples import check_trajectory
from alcpso.solvers import largescale, solve
from alcpso.task import environment, problems
from alcpso.task.problem import TimeJerkProblem


def moving(name="zhao2022_6x6", k_t=1.0, share=0.4):
    """The task starting at ``share`` of each joint's velocity limit (towards its next plan point), with a
    start acceleration, and ending at speed too."""
    p = TimeJerkProblem.from_environment(problems.task(name), k_t=k_t)
    V, A = np.asarray(p.limits.velocity_deg_s), np.asarray(p.limits.acceleration_deg_s2)
    W = p.waypoints
    ends = spline.Ends(share * V * np.sign(W[:, 1] - W[:, 0]), 0.3 * A * np.sign(W[:, 1] - W[:, 0]),
                       0.25 * V * np.sign(W[:, -1] - W[:, -2]), -0.2 * A * np.sign(W[:, -1] - W[:, -2]))
    return replace(p, ends=ends)


def test_the_spline_is_scipys_clamped_cubic_through_its_knots():
    rng = np.random.default_rng(0)
    W = rng.normal(size=(3, 6)) * 20
    H = rng.uniform(0.5, 2.0, (4, 7))
    ends = spline.Ends(*map(np.array, ([1.0, -2.0, 0.5], [0.3, 0.0, -1.0], [-0.7, 0.2, 0.0], [0.1, -0.4, 0.9])))
    k = spline.solve(H, W, ends)
    for p in range(4):
        t = np.concatenate([[0.0], np.cumsum(H[p])])
        for j in range(3):
            cs = CubicSpline(t, k.q[p, j], bc_type=((1, ends.v0[j]), (1, ends.v1[j])))
            np.testing.assert_allclose(cs(t, 2), k.M[p, j], atol=1e-9)
            assert cs(0.0, 2) == pytest.approx(ends.a0[j], abs=1e-9)
            assert cs(t[-1], 2) == pytest.approx(ends.a1[j], abs=1e-9)
            np.testing.assert_array_equal(k.q[p, j][[0, 2, 3, 4, 5, 7]], W[j])
    single = spline.solve_single(H[:1], W, ends)
    np.testing.assert_allclose(single.Mk, k.Mk[:, :, :1], atol=1e-12)
    rest = spline.solve(H, W)
    same = spline.solve(H, W, spline.Ends(*np.zeros((4, 3))))
    assert np.array_equal(rest.Mk, same.Mk) and np.array_equal(rest.qk, same.qk)      # bit for bit at rest


def test_the_tangent_and_the_smooth_rows_are_exact_with_moving_ends():
    p = moving(k_t=0.5)
    W, ends = p.waypoints, p.ends
    H = np.random.default_rng(2).uniform(1.0, 3.0, (3, p.intervals))
    _, dq, dM = spline.tangent(H, W, ends=ends)
    eps = 1e-6
    for i in range(p.intervals):
        e = np.zeros(p.intervals)
        e[i] = eps
        up, down = spline.solve(H + e, W, ends), spline.solve(H - e, W, ends)
        np.testing.assert_allclose(dM[i], (up.Mk - down.Mk) / (2 * eps), atol=1e-5)
        np.testing.assert_allclose(dq[i], (up.qk - down.qk) / (2 * eps), atol=1e-5)
    h = H[0]
    s = p.smooth(h, jacobian=True)
    fd = np.stack([(p.smooth(h + eps * u).c[0] - p.smooth(h - eps * u).c[0]) / (2 * eps) for u in np.eye(h.size)], 1)
    np.testing.assert_allclose(s.dc[0], fd, rtol=1e-5, atol=1e-6)


def test_the_nlp_with_moving_ends_has_exact_derivatives():
    pytest.importorskip("casadi")
    p = moving(k_t=0.5)
    nlp = largescale.Nlp(p, 1e-9)
    rng = np.random.default_rng(3)
    x = nlp.x0(p.uniform_start() * rng.uniform(0.7, 1.3, p.intervals)) * rng.uniform(0.9, 1.1, nlp.nx)
    eps = 1e-6

    def jacobian(y):
        return sparse.csc_matrix((nlp.jacobian(y), nlp.jac_row, nlp.jac_colind), shape=(nlp.ng, nlp.nx)).toarray()

    E = np.eye(nlp.nx) * eps
    fd = np.array([(nlp.constraints(x + e) - nlp.constraints(x - e)) / (2 * eps) for e in E]).T
    np.testing.assert_allclose(jacobian(x), fd, rtol=1e-5, atol=1e-6)
    g = np.array([(nlp.objective(x + e) - nlp.objective(x - e)) / (2 * eps) for e in E])
    np.testing.assert_allclose(nlp.gradient(x), g, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("method", ["sqp", "recommended"])
@pytest.mark.parametrize("k_t", [1.0, 0.5])
def test_a_plan_from_a_moving_robot_starts_there_and_holds_every_limit(method, k_t):
    p = moving(k_t=k_t)
    r = solve(p, method, None, seed=1)
    assert r.max_violation <= 1e-7, r.message
    traj = p.trajectory(r.h)
    T = traj.duration
    for order, start, end in ((1, p.ends.v0, p.ends.v1), (2, p.ends.a0, p.ends.a1)):
        at_start, at_end = traj(np.array([0.0]), order)[0], traj(np.array([T]), order)[0]
        np.testing.assert_allclose(at_start, start, rtol=0, atol=1e-12 * (1 + np.abs(start).max()))
        np.testing.assert_allclose(at_end, end, rtol=0, atol=1e-9 * (1 + np.abs(end).max()))
    assert check_trajectory(traj, p.limits, 1000.0).worst_ratio <= 1 + 1e-9


def test_ends_in_a_task_file_and_their_bad_values(tmp_path):
    text = resources.data("problems", "zhao2022_6x6.toml").read_text()
    f = tmp_path / "t.toml"

    def load(extra):
        f.write_text(text.replace("[waypoints]\n", f"[waypoints]\n{extra}\n", 1))
        return environment.load(f)

    env = load("start_velocity_deg_s = [1.0, 0, 0, 0, 0, -1.0]")
    p = TimeJerkProblem.from_environment(env)
    assert p.ends.v0.tolist() == [1.0, 0, 0, 0, 0, -1.0] and p.ends.a1.tolist() == [0.0] * 6
    assert TimeJerkProblem.from_environment(load("end_velocity_deg_s = [0, 0, 0, 0, 0, 0]")).ends is None
    with pytest.raises(InputError, match="start_velocity_deg_s needs 6 finite values"):
        TimeJerkProblem.from_environment(load("start_velocity_deg_s = [1.0]"))
    with pytest.raises(InputError, match=r"end_acceleration_deg_s2: the end acceleration of joint 1, 1e\+06, is"):
        TimeJerkProblem.from_environment(load("end_acceleration_deg_s2 = [1e6, 0, 0, 0, 0, 0]"))
