"""The torque-rate family, |dτ/dt| <= R per joint: its check bounds the rate dense sampling finds and
vouches for 1 kHz; its SLSQP rows and its NLP rows have exact first derivatives and the documented
Hessian; IPOPT and SLSQP reach one optimum where it binds; the task file's key is read and refused as the
torque's is; the CSV check sees the rate."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("pinocchio")
ca = pytest.importorskip("casadi")

from alcpso.base import resources  # noqa: E402
from alcpso.base.errors import InputError  # noqa: E402
from alcpso.models.dynamics import along  # noqa: E402
from alcpso.models.samples import check_samples  # noqa: E402
from alcpso.solvers import largescale, solve  # noqa: E402
from alcpso.task import environment, problems, torques  # noqa: E402
from alcpso.task.limits import dynamic  # noqa: E402
from alcpso.task.problem import TimeJerkProblem  # noqa: E402
from tests.test_limits import _central, _jacobian, _point, assert_hessian_exact  # noqa: E402

pytestmark = pytest.mark.xdist_group("torque_rate")


@pytest.fixture(scope="module")
def ur5():
    """ur5_torque with a rate limit at 0.6 of what its unlimited minimum-time plan reaches (it binds)."""
    env = problems.task("ur5_torque")
    p = TimeJerkProblem.from_environment(env, k_t=1.0)
    h = solve(p, "sqp", env).h
    peak = np.abs(torques.rates(p.dynamics, p.knots(h[None]), h[None], 8)).max(axis=(0, 1, 2))
    limit = tuple(float(x) for x in np.maximum(0.6 * peak, 1.0))
    env = replace(env, limits=replace(env.limits, torque_rate_nm_s=limit))
    return env, replace(p, limits=env.limits), h


def _rate_columns(p):
    return [i for i, name in enumerate(p.constraint_names) if name.startswith("torque_rate[")]


def _dense_rate(p, h, rate_hz):
    """max |Δτ| / Δt per joint at rate_hz: a lower bound of max |dτ/dt| nobody here derived."""
    t, samples = p.trajectory(h).sample(rate_hz)
    tau = along(p.dynamics, samples)
    dt = np.diff(t)
    ok = dt > 1e-9
    return (np.abs(np.diff(tau, axis=0))[ok] / dt[ok, None]).max(axis=0)


def test_the_columns_are_named_and_bound_what_dense_sampling_finds(ur5):
    env, p, h = ur5
    cols = _rate_columns(p)
    assert [p.constraint_names[i] for i in cols] == [f"torque_rate[q{j + 1}]" for j in range(6)]
    assert {p.constraint_units[i] for i in cols} == {"N m/s"}
    rng = np.random.default_rng(1)
    for scale in (1.0, 1.3, 2.0):
        hh = h * scale * rng.uniform(0.9, 1.1, h.size)
        bound = p.evaluate(hh[None]).g[0, cols] + np.asarray(p.limits.torque_rate_nm_s)
        dense = _dense_rate(p, hh, 20_000.0)
        assert np.all(dense <= bound + 1e-9)
        assert np.all(bound <= dense * 1.01 + 1e-6)          # and it is tight, not a crude cap


def test_a_feasible_verdict_holds_at_1khz(ur5):
    env, p, _ = ur5
    h = solve(p, "sqp", env).h
    rng = np.random.default_rng(0)
    H = h * rng.uniform(1.0, 1.03, (80, p.intervals)) * rng.uniform(1.0, 1.05, (80, 1))
    e = p.evaluate(H)
    feasible = np.nonzero(e.max_violation <= 0.0)[0]
    assert 5 <= feasible.size < H.shape[0]
    R = np.asarray(p.limits.torque_rate_nm_s)
    for i in feasible:
        assert (_dense_rate(p, H[i], 1000.0) / R).max() <= 1.0
    # The controller file's check sees the rate too: the infeasible rows go over it there.
    worst = int(np.argmax(e.g[:, _rate_columns(p)].max(axis=1)))
    assert e.g[worst, _rate_columns(p)].max() > 0
    t, samples = p.trajectory(H[worst]).sample(1000.0)
    check = check_samples(t, {**samples, "torque": along(p.dynamics, samples)}, p.limits)
    assert check.ratio["torque_rate"].max() > 1.0


def test_the_slsqp_rows_have_exact_derivatives(ur5):
    _, p, h = ur5
    hh = h * np.random.default_rng(4).uniform(0.8, 1.2, h.size)
    s = p.smooth(hh[None], jacobian=True)
    fd = _central(lambda x: p.smooth(x[None]).c[0], hh, 1e-7).T
    scale = np.abs(fd).max()
    np.testing.assert_allclose(s.dc[0], fd, rtol=1e-5, atol=1e-6 * scale)


def test_the_nlp_rows_have_exact_first_derivatives(ur5):
    _, p, _ = ur5
    nlp = largescale.Nlp(p, 1e-9)
    x, _ = _point(p, nlp)
    jac = _central(nlp.constraints, x, 1e-6).T
    np.testing.assert_allclose(_jacobian(nlp, x), jac, rtol=1e-6, atol=1e-6 * np.abs(jac).max())


def test_the_hessian_is_exact_where_the_torque_is_affine(ur5, monkeypatch):
    """With an affine τ(y), dτ/dt = A ẏ is exact in the curvature of ẏ = (q̇, q̈, q⃛) in the NLP's
    variables, which the Hessian carries (the jerk's 1/h among them)."""
    _, p, _ = ur5
    N = p.joints
    A = np.random.default_rng(5).normal(size=(N, 3 * N)) * 0.1

    def affine_torque(dynamics):
        y = ca.SX.sym("y", 3 * N)
        tau = ca.mtimes(ca.DM(A), y) + 1.0
        return ca.Function("affine", [y], [tau, ca.densify(ca.jacobian(tau, y))])

    def affine_rate(dynamics):
        y, yd = ca.SX.sym("y", 3 * N), ca.SX.sym("yd", 3 * N)
        rate = ca.mtimes(ca.DM(A), yd)
        return ca.Function("affine_rate", [y, yd], [rate, ca.DM.zeros(N, 3 * N), ca.DM(A)])

    monkeypatch.setattr(dynamic, "_torque_jacobian", affine_torque)
    monkeypatch.setattr(dynamic, "_rate_jacobian", affine_rate)
    assert_hessian_exact(replace(p, k_t=0.5, dynamics=replace_dynamics(p.dynamics)), sigma=1.5)


def replace_dynamics(dynamics):
    """A copy without its mapped casadi functions, so that the monkeypatched ones are used."""
    import copy

    fresh = copy.copy(dynamics)
    for key in ("_torque_jacobian", "_rate_jacobian", "_rate_maps"):
        fresh.__dict__.pop(key, None)
    return fresh


@pytest.mark.parametrize("k_t", [1.0, 0.5])
def test_ipopt_and_slsqp_reach_one_optimum_where_the_rate_binds(ur5, k_t):
    env, p, _ = ur5
    q = replace(p, k_t=k_t)
    a = largescale.run(q)
    ref = solve(q, "sqp", env)
    free = solve(replace(q, limits=replace(q.limits, torque_rate_nm_s=None)), "sqp", env)
    assert a.max_violation <= 1e-7 and ref.feasible
    assert abs(a.objective - ref.objective) <= 1e-6 * abs(ref.objective), (a.objective, ref.objective)
    if k_t == 1.0:                  # at minimum time the limit costs something: it binds
        assert ref.objective > free.objective * (1 + 1e-3)
    assert (_dense_rate(q, a.h, 1000.0) / np.asarray(q.limits.torque_rate_nm_s)).max() <= 1.0


def test_the_task_file_key_is_read_and_refused_as_the_torques_is(tmp_path):
    text = resources.data("problems", "ur5_torque.toml").read_text()
    urdf = resources.data("robots", "ur5_inertial.urdf")
    text = text.replace('urdf = "../robots/ur5_inertial.urdf"', f'urdf = "{urdf}"')

    def load(value, base=text):
        f = tmp_path / "t.toml"
        f.write_text(base.replace("[limits]\n", f"[limits]\ntorque_rate_nm_s = {value}\n", 1))
        return environment.load(f)

    assert load("900.0").limits.torque_rate_nm_s == (900.0,) * 6
    assert load("[1, 2, 3, 4, 5, 6]").limits.torque_rate_nm_s == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    for bad, said in [('"robot"', "neither a URDF nor joint_limits.yaml states it"), ("-1.0", "must be > 0"),
                      ("[1.0, 2.0]", "6")]:
        with pytest.raises(InputError, match="torque_rate_nm_s") as e:
            load(bad)
        assert said in str(e.value)
    paper = resources.data("problems", "paper.toml").read_text()
    with pytest.raises(InputError, match=r"torque_rate_nm_s needs a \[robot\] with inertias"):
        load("5.0", paper)
