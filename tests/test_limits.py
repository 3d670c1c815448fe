"""The limit families: one definition read by every solver path. g's columns are the families' columns;
the torque family's NLP rows (RNEA written out in casadi, against Pinocchio) have exact first derivatives
and the documented Hessian; IPOPT and SLSQP reach the same optimum on the torque-limited UR5; a verdict of
"feasible" holds at 1 kHz; the compiled torque function equals casadi's virtual machine."""

from __future__ import annotations

import shutil
from dataclasses import replace

import numpy as np
import pytest
from scipy import sparse

from alcpso.task import limits, problems
from alcpso.task.problem import TimeJerkProblem


def test_g_is_the_families_columns_in_order(paper_problem):
    p = paper_problem
    e = p.evaluate(p.uniform_start())
    cols = [f.columns(p) for f in p.families]
    assert [type(f).__name__ for f in p.families] == ["Velocity", "Acceleration", "Jerk", "TotalTime"]
    assert e.g.shape[1] == len(p.constraint_names) == len(p.constraint_units) == sum(len(c.names) for c in cols)
    lim = p.limits
    np.testing.assert_array_equal(p.constraint_limits, np.concatenate(
        [lim.velocity_deg_s, lim.acceleration_deg_s2, lim.jerk_deg_s3, [lim.total_time_s]]))
    # Each family's check, by itself, is its block of g.
    b = limits.Batch(p, p.uniform_start()[None], p.knots(p.uniform_start()))
    np.testing.assert_array_equal(np.concatenate([f.check(b) for f in p.families], axis=1), e.g)


pin = pytest.importorskip("pinocchio")
ca = pytest.importorskip("casadi")

from alcpso.solvers import largescale, solve  # noqa: E402
from alcpso.task.limits import dynamic  # noqa: E402


@pytest.fixture(scope="module")
def ur5():
    env = problems.task("ur5_torque")
    return env, TimeJerkProblem.from_environment(env, k_t=1.0)


def test_symbolic_rnea_is_pinocchios(ur5):
    _, p = ur5
    dyn = p.dynamics
    f = dyn.symbolic()
    Y = np.random.default_rng(0).uniform(-200.0, 200.0, (50, 3 * dyn.joints))
    N = dyn.joints
    ref = dyn.torques(Y[:, :N], Y[:, N:2 * N], Y[:, 2 * N:])
    np.testing.assert_allclose(np.array(f.map(50)(Y.T)).T, ref, rtol=0, atol=1e-10 * np.abs(ref).max())


def _jacobian(nlp, x):
    return sparse.csc_matrix((nlp.jacobian(x), nlp.jac_row, nlp.jac_colind), shape=(nlp.ng, nlp.nx)).toarray()


def _hessian(nlp, x, sigma, lam):
    H = sparse.csc_matrix((nlp.hessian(x, sigma, lam), nlp.hess_row, nlp.hess_colind),
                          shape=(nlp.nx, nlp.nx)).toarray()
    return H + np.triu(H, 1).T


def _point(p, nlp, seed=3):
    rng = np.random.default_rng(seed)
    x = nlp.x0(p.uniform_start() * rng.uniform(0.02, 0.05, p.intervals)) * rng.uniform(0.9, 1.1, nlp.nx)
    return x, rng.normal(size=nlp.ng)


def _central(fun, x, eps):
    E = np.eye(x.size) * eps
    return np.array([(fun(x + e) - fun(x - e)) / (2 * eps) for e in E])


def test_the_torque_and_energy_rows_have_exact_first_derivatives(ur5):
    env, p = ur5
    q = replace(p, k_e=1e-3, k_t=0.5)
    nlp = largescale.Nlp(q, 1e-9)
    x, _ = _point(q, nlp)
    eps = 1e-6
    grad = _central(nlp.objective, x, eps)
    np.testing.assert_allclose(nlp.gradient(x), grad, rtol=1e-6, atol=1e-6 * np.abs(grad).max())
    jac = _central(nlp.constraints, x, eps).T
    np.testing.assert_allclose(_jacobian(nlp, x), jac, rtol=1e-6, atol=1e-6 * np.abs(jac).max())


def test_the_hessian_is_exact_where_the_torque_is_affine(ur5, monkeypatch):
    """The Hessian is Gauss-Newton in tau (its own curvature left out): with an affine tau(y) that is
    exact, so the chain rule through the spline's curvature, the energy's weights and the index maps are
    checked against central differences of the Lagrangian's gradient."""
    env, p = ur5
    N = p.joints
    A = np.random.default_rng(5).normal(size=(N, 3 * N)) * 0.1

    def affine(dynamics):
        y = ca.SX.sym("y", 3 * N)
        tau = ca.mtimes(ca.DM(A), y) + 1.0
        return ca.Function("affine", [y], [tau, ca.densify(ca.jacobian(tau, y))])

    monkeypatch.setattr(dynamic, "_torque_jacobian", affine)
    assert_hessian_exact(replace(p, k_e=1e-2, k_t=0.5), sigma=2.0)


def assert_hessian_exact(problem, sigma: float) -> None:
    """The NLP's Hessian of sigma f + lam' g against central differences of its gradient, at a point."""
    nlp = largescale.Nlp(problem, 1e-9)
    x, lam = _point(problem, nlp)

    def lagrangian_gradient(y):
        return sigma * nlp.gradient(y) + _jacobian(nlp, y).T @ lam

    hess = _central(lagrangian_gradient, x, 1e-6)
    np.testing.assert_allclose(_hessian(nlp, x, sigma, lam), hess, rtol=1e-5, atol=1e-6 * np.abs(hess).max())


@pytest.mark.parametrize("k_t", [1.0, 0.5, 0.0])
def test_ipopt_and_slsqp_reach_one_optimum_on_the_torque_limited_ur5(ur5, k_t):
    env, p = ur5
    q = replace(p, k_t=k_t)
    a = largescale.run(q)
    ref = solve(q, "sqp", env)
    assert a.max_violation <= 1e-7 and ref.feasible
    assert abs(a.objective - ref.objective) <= 1e-6 * abs(ref.objective), (a.objective, ref.objective)


def test_recommended_takes_the_large_scale_path_for_a_task_with_dynamics(ur5):
    env, p = ur5
    r = solve(p, env=env, seed=1)
    assert r.message.startswith("recommended: large-scale path") and r.max_violation <= 1e-7


def test_a_feasible_verdict_holds_at_1khz(ur5):
    """Perturbed optima, judged by evaluate: every one called feasible stays within its torque limits
    when its trajectory is sampled at 1 kHz."""
    env, p = ur5
    h = solve(p, "sqp", env).h
    rng = np.random.default_rng(0)
    H = h * rng.uniform(1.0, 1.03, (120, p.intervals)) * rng.uniform(1.0, 1.05, (120, 1))
    e = p.evaluate(H)
    feasible = np.nonzero(e.max_violation <= 0.0)[0]
    assert 10 <= feasible.size < H.shape[0]
    T = np.asarray(p.limits.torque_nm)
    for i in feasible:
        traj = p.trajectory(H[i])
        t = np.arange(0.0, traj.duration, 1e-3)
        tau = p.dynamics.torques(traj(t, 0), traj(t, 1), traj(t, 2))
        assert (np.abs(tau) / T).max() <= 1.0


def test_the_compiled_torque_function_equals_the_virtual_machine(ur5, monkeypatch, tmp_path):
    _, p = ur5
    N = p.joints
    Y = np.random.default_rng(2).uniform(-90.0, 90.0, (3 * N, 20))
    monkeypatch.setenv("ALCPSO_CACHE", str(tmp_path / "cache"))
    fresh = replace(p).dynamics
    fresh.__dict__.pop("_torque_jacobian", None)
    compiled = dynamic._torque_jacobian(fresh)
    if shutil.which("gcc"):                          # without a compiler both are casadi's virtual machine
        assert list((tmp_path / "cache").glob("alcpso_torque_jacobian-*.so"))
    fresh.__dict__.pop("_torque_jacobian", None)
    monkeypatch.setenv("ALCPSO_COMPILE", "0")
    vm = dynamic._torque_jacobian(fresh)
    for a, b in zip(compiled.map(20)(Y), vm.map(20)(Y)):
        np.testing.assert_allclose(np.array(a), np.array(b), rtol=1e-12, atol=1e-9)
