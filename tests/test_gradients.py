"""Exact derivatives with respect to h (spline.tangent, problem.smooth) against central differences, on
the paper's task, suite tasks and a random task; SLSQP with them reaches the same optimum."""

from dataclasses import replace

import numpy as np
import pytest

from alcpso.models import spline
from alcpso.solvers.sqp import sqp
from alcpso.task import environment, problems
from alcpso.task.problem import TimeJerkProblem
from alcpso.task.waypoints import plan_points

TASKS = {
    "paper": lambda: environment.load(),
    "circle_13": lambda: problems.task("circle_13"),
    "five_joint": lambda: problems.task("five_joint"),
    "random": lambda: problems.random_task(4, 9, seed=5),
}


def random_h(p: TimeJerkProblem, rng, rows=3) -> np.ndarray:
    return p.uniform_start() * rng.uniform(0.3, 1.3, size=(rows, p.intervals))


def central(fun, H: np.ndarray, rel: float = 1e-6) -> np.ndarray:
    """(P, ..., n) central differences of fun (a batch function) along each h_i, one batched call."""
    P, n = H.shape
    d = rel * H                                          # (P, n)
    X = np.repeat(H[:, None, :], 2 * n, axis=1)
    idx = np.arange(n)
    X[:, idx, idx] += d
    X[:, n + idx, idx] -= d
    Y = fun(X.reshape(-1, n))
    Y = Y.reshape(P, 2 * n, *Y.shape[1:])
    D = (Y[:, :n] - Y[:, n:]) / (2.0 * d.reshape(P, n, *([1] * (Y.ndim - 2))))
    return np.moveaxis(D, 1, -1)


def assert_close(exact: np.ndarray, fd: np.ndarray, value: np.ndarray, H: np.ndarray, rel: float = 1e-6,
                 step: float = 1e-6) -> None:
    """Per row (one output's gradient): |exact - fd| <= rel * the row's largest entry, plus the
    differences' own rounding (about 100 eps |value| / (step h_i): it is what remains on rows whose
    gradient is ~0, such as the velocity next to a rest end)."""
    scale = np.abs(exact).max(axis=-1, keepdims=True)
    value = np.abs(value).reshape(*value.shape, *([1] * (exact.ndim - value.ndim)))
    H = H.reshape(H.shape[0], *([1] * (exact.ndim - 2)), H.shape[1])
    rounding = 100 * np.finfo(float).eps * np.maximum(value, 1.0) / (step * H)
    err = np.abs(exact - fd) - rel * scale
    assert np.all(err <= rounding), float((err / np.maximum(scale, 1e-300)).max())


@pytest.mark.parametrize("name", list(TASKS))
@pytest.mark.parametrize("k_t", [1.0, 0.5, 0.0])
def test_objective_and_constraint_jacobians_match_central_differences(name, k_t):
    p = TimeJerkProblem.from_environment(TASKS[name](), k_t=k_t)
    H = random_h(p, np.random.default_rng(7))
    s = p.smooth(H, jacobian=True)
    assert s.df.shape == H.shape and s.dc.shape == (*s.c.shape, p.intervals)
    assert_close(s.df, central(lambda X: p.smooth(X).f, H), s.f, H)
    assert_close(s.dc, central(lambda X: p.smooth(X).c, H), s.c, H)
    same = p.smooth(H)
    assert np.array_equal(same.f, s.f) and np.array_equal(same.c, s.c)


def test_spline_tangent_along_arbitrary_directions():
    W = plan_points(problems.task("circle_25"))
    rng = np.random.default_rng(3)
    H = rng.uniform(0.5, 3.0, size=(2, W.shape[1] + 1))
    dH = rng.normal(size=(3, *H.shape))
    _, dq, dM = spline.tangent(H, W, dH)
    e = 1e-6
    for d in range(3):
        kp, km = spline.solve(H + e * dH[d], W), spline.solve(H - e * dH[d], W)
        for exact, fd in ((dM[d], (kp.Mk - km.Mk) / (2 * e)), (dq[d], (kp.qk - km.qk) / (2 * e))):
            assert np.abs(exact - fd).max() <= 1e-6 * np.abs(exact).max()


def test_the_uniform_start_and_a_clamped_vertex_too():
    """At h_i = T_m / n (the SQP's start) many vertices clamp to an interval's end; still exact."""
    p = TimeJerkProblem.from_environment(problems.task("circle_13"), k_t=0.5)
    H = p.uniform_start()[None, :]
    s = p.smooth(H, jacobian=True)
    assert_close(s.dc, central(lambda X: p.smooth(X).c, H), s.c, H)


@pytest.mark.parametrize("k_t", [1.0, 0.0])
def test_slsqp_with_exact_gradients_reaches_the_finite_difference_optimum(k_t):
    env = environment.load()
    p = TimeJerkProblem.from_environment(env, k_t=k_t)
    exact = sqp(p, replace(env.sqp, gradient="exact"))
    fd = sqp(p, replace(env.sqp, gradient="fd"))
    assert exact.feasible and fd.feasible
    assert exact.objective <= fd.objective * (1 + 1e-7)


@pytest.mark.parametrize("name", ["paper", "five_joint"])
def test_screened_slsqp_reaches_the_same_optimum(name):
    env = TASKS[name]()
    for k_t in (1.0, 0.0):
        p = TimeJerkProblem.from_environment(env, k_t=k_t)
        full = sqp(p, replace(env.sqp, screen=0.0))
        screened = sqp(p, replace(env.sqp, screen=0.5))
        assert full.feasible and screened.feasible
        assert screened.objective == pytest.approx(full.objective, rel=1e-7)
