"""The time-jerk problem: batch against one-by-one, dense sampling against the reported maxima."""

import numpy as np
import pytest

from alcpso.base.errors import InputError
from alcpso.schema import Limits
from alcpso.task.problem import BLOCK_ELEMENTS, TimeJerkProblem


def test_uniform_start_is_the_papers_initial_column(paper_problem):
    h = paper_problem.uniform_start()
    assert np.array_equal(h, np.full(8, 7.5))
    e = paper_problem.evaluate(h)
    assert e.total_time[0] == 60.0
    assert e.jerk_integral[0] == pytest.approx(0.1120, abs=5e-5)
    assert e.objective[0] == pytest.approx(3 * 60.0)            # K_T = 1: N * sum(h)
    assert e.max_violation[0] == 0.0
    assert paper_problem.constraint_names[:3] == ["velocity[q1]", "velocity[q2]", "velocity[q3]"]
    assert e.g.shape == (1, 10)


@pytest.mark.parametrize("k_t", [1.0, 0.5, 0.0])
def test_objective_is_the_weighted_sum_of_its_parts(env, k_t):
    p = TimeJerkProblem.from_environment(env, k_t=k_t)
    h = np.array([0.2527, 4.8729, 5.2656, 3.2660, 5.1017, 5.2044, 3.9063, 0.2826])
    e = p.evaluate(h)
    assert e.objective[0] == pytest.approx(k_t * 3 * e.total_time[0] + 100 * (1 - k_t) * e.jerk_integral[0])


def test_batch_equals_one_by_one(paper_problem, rng):
    """Bit for bit, also for a swarm large enough to go in several blocks."""
    H = rng.uniform(0.1, 15.0, size=(2000, 8))
    batch = paper_problem.evaluate(H)
    assert 2000 * 9 * 3 > 3 * BLOCK_ELEMENTS                 # 4 blocks of 500 rows
    assert paper_problem.block_rows(2000) == 500 and paper_problem.block_rows(400) == 400
    for p in [*range(0, 64, 7), 499, 500, 1999]:
        one = paper_problem.evaluate(H[p])
        for field in ("objective", "total_time", "jerk_integral"):
            assert getattr(one, field)[0] == getattr(batch, field)[p]
        assert np.array_equal(one.g[0], batch.g[p])


def _dense_check(problem, h, rate=1000.0):
    """Sample at 1 kHz (plus the knots) and compare the maxima with the constraints."""
    traj = problem.trajectory(h)
    t = np.union1d(np.arange(0.0, traj.duration, 1.0 / rate), traj.knot_times)
    e = problem.evaluate(h)
    N = problem.joints
    reported = e.g[0, :3 * N] + problem.constraint_limits[:3 * N]
    v, a, j = (np.abs(traj(t, order)).max(axis=0) for order in (1, 2, 3))
    # acceleration is piecewise linear and jerk piecewise constant: knots hold their maxima exactly
    assert np.allclose(a, reported[N:2 * N], rtol=1e-9, atol=0)
    assert np.allclose(j, reported[2 * N:], rtol=1e-9, atol=0)
    # the velocity peak may fall between samples: never above the reported maximum, and below it
    # by at most the sampling bound |jerk| (dt/2)^2 / 2 at a smooth extremum
    assert np.all(v <= reported[:N] * (1 + 1e-9))
    assert np.all(reported[:N] - v <= j * (0.5 / rate) ** 2 / 2 + 1e-9 * reported[:N])
    # and at the extremum times themselves (where a = 0), sampling gives the maximum to 1e-9
    M = traj.knot_accelerations
    hh = traj.h
    cross = M[:, :-1] * M[:, 1:] < 0
    s = np.where(cross, hh * M[:, :-1] / np.where(cross, M[:, :-1] - M[:, 1:], 1.0), 0.0)
    t_star = (traj.knot_times[:-1] + s)[cross]
    t_all = np.union1d(t, t_star)
    v_all = np.abs(traj(t_all, 1)).max(axis=0)
    assert np.allclose(v_all, reported[:N], rtol=1e-9, atol=0)


def test_dense_sampling_reaches_the_reported_maxima(paper_problem, rng):
    for h in [paper_problem.uniform_start(),
              np.array([0.2527, 4.8729, 5.2656, 3.2660, 5.1017, 5.2044, 3.9063, 0.2826]),
              *rng.uniform(0.3, 12.0, size=(3, 8))]:
        _dense_check(paper_problem, h)


def test_another_arm_with_per_joint_limits(rng):
    W = np.cumsum(rng.normal(0, 10, size=(5, 12)), axis=1)
    limits = Limits((4, 5, 6, 7, 8), (3, 3, 4, 4, 5), (5, 6, 7, 8, 9), 90.0)
    p = TimeJerkProblem(W, limits, alpha=10.0, k_t=0.3)
    assert p.intervals == 13 and p.evaluate(np.ones(13)).g.shape == (1, 16)
    _dense_check(p, rng.uniform(1, 10, 13))
    e = p.evaluate(np.full(13, 2.0))
    assert e.g[0, -1] == pytest.approx(26.0 - 90.0)
    assert e.g[0, 5 + 4] == pytest.approx(np.abs(p.knots(np.full(13, 2.0)).M[0, 4]).max() - 5)


@pytest.mark.parametrize("h, match", [([1.0] * 7, "8 values"), ([1.0] * 7 + [0.0], "must lie in"),
                                      ([1.0] * 7 + [np.nan], "must lie in")])
def test_bad_h(paper_problem, h, match):
    with pytest.raises(InputError, match=match):
        paper_problem.evaluate(h)


def test_bad_waypoints_and_weights(env):
    with pytest.raises(InputError, match="finite"):
        TimeJerkProblem(np.array([[0.0, np.nan, 1.0]]), Limits((1,), (1,), (1,), 1), 1.0, 0.5)
    with pytest.raises(InputError, match="k_t"):
        TimeJerkProblem.from_environment(env, k_t=1.5)
    with pytest.raises(InputError, match="joints"):
        TimeJerkProblem(np.zeros((2, 3)), Limits((1,), (1,), (1,), 1), 1.0, 0.5)
