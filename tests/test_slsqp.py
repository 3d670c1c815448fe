"""SLSQP in lockstep (alcpso.solvers.slsqp) against scipy's own SLSQP driver, start by start."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import minimize

from alcpso.solvers import slsqp
from alcpso.solvers.space import FeasibleSampler, box, uniform_on_simplex
from alcpso.solvers.sqp import _Batch, multistart, run_starts
from alcpso.task import problems
from alcpso.task.problem import TimeJerkProblem

pytestmark = pytest.mark.skipif(slsqp._routine() is None, reason="this scipy has no reverse-communication SLSQP")


def problem(name="paper", k_t=0.5):
    env = problems.task(name)
    return env, TimeJerkProblem.from_environment(env, k_t=k_t)


def scipy_run(p, settings, x0):
    """The same run through scipy.optimize.minimize: what minimize_many must equal."""
    lo, hi = box(p, settings.lo_fraction)
    f0 = abs(float(p.smooth(p.uniform_start()).f[0]))
    batch = _Batch(p, "exact", settings.fd_step, f0)

    def part(i):
        return lambda x: batch(np.asarray(x, dtype=float)[None, :])[i][0]

    iterates = [np.clip(x0, lo, hi)]
    res = minimize(part(0), iterates[0], jac=part(1), method="SLSQP", bounds=list(zip(lo, hi)),
                   constraints=[{"type": "ineq", "fun": part(2), "jac": part(3)}],
                   options={"maxiter": settings.maxiter, "ftol": settings.ftol},
                   callback=lambda xk: iterates.append(np.array(xk)))
    return res, iterates


@pytest.mark.parametrize("name,k_t", [("paper", 1.0), ("paper", 0.0), ("five_joint", 0.5), ("random_6x10", 1.0)])
def test_one_start_is_scipys_run_bit_for_bit(name, k_t):
    env, p = problem(name, k_t)
    x0 = FeasibleSampler(p, env.sqp.lo_fraction)(np.random.default_rng(3), 1)[0]
    run, = run_starts(p, env.sqp, x0[None, :])
    res, iterates = scipy_run(p, env.sqp, x0)
    assert np.array_equal(run.x, np.clip(res.x, *box(p, env.sqp.lo_fraction)))
    assert run.nit == res.nit and run.message == res.message
    assert np.array_equal(run.iterates, np.array(iterates))


def test_many_starts_in_lockstep_end_where_each_ends_alone():
    """Batched rows are solved by the Thomas loop and a single row by LAPACK, so the runs agree to
    rounding, not bit for bit: same optimum, same messages."""
    env, p = problem("paper", 0.5)
    rng = np.random.default_rng(5)
    X = np.vstack([p.uniform_start(), FeasibleSampler(p, env.sqp.lo_fraction)(rng, 5)])
    together = run_starts(p, env.sqp, X)
    for x0, run in zip(X, together):
        alone, = run_starts(p, env.sqp, x0[None, :])
        assert run.message == alone.message
        np.testing.assert_allclose(run.x, alone.x, rtol=1e-7)
        assert abs(run.nit - alone.nit) <= 0.2 * alone.nit + 2


def test_the_public_minimize_fallback_gives_the_same_optima(monkeypatch):
    env, p = problem("five_joint", 1.0)
    settings = replace(env.sqp, starts=6)
    lockstep = multistart(p, settings, seed=4)
    monkeypatch.setattr(slsqp, "_routine", lambda: None)
    fallback = multistart(p, settings, seed=4)
    assert lockstep.feasible and fallback.feasible
    assert fallback.objective == pytest.approx(lockstep.objective, rel=1e-9)


def test_a_private_routine_that_refuses_its_arguments_falls_back_with_a_warning(monkeypatch):
    env, p = problem("paper", 1.0)
    settings = replace(env.sqp, starts=3)
    lockstep = multistart(p, settings, seed=2)

    def other_scipy(*args):
        raise TypeError("slsqp() takes 9 positional arguments")

    monkeypatch.setattr(slsqp, "_routine", lambda: other_scipy)
    with pytest.warns(RuntimeWarning, match="one by one"):
        fallback = multistart(p, settings, seed=2)
    assert fallback.objective == pytest.approx(lockstep.objective, rel=1e-9)


def test_finite_difference_gradients_batch_every_start_too():
    env, p = problem("paper", 1.0)
    exact = run_starts(p, env.sqp, p.uniform_start()[None, :])[0]
    fd = run_starts(p, replace(env.sqp, gradient="fd"), p.uniform_start()[None, :])[0]
    e = p.evaluate(np.array([exact.x, fd.x]))
    assert e.objective[1] == pytest.approx(e.objective[0], rel=1e-7)
    assert fd.nfev > exact.nfev            # 2n + 1 points per x against 1 + n


def test_starts_that_fail_at_once_do_not_hold_up_the_others():
    """Points of the simplex far outside the limits stop after one iteration ("inequality
    constraints incompatible") while the uniform start converges."""
    env, p = problem("circle_13", 0.5)
    X = np.vstack([p.uniform_start(), uniform_on_simplex(np.random.default_rng(1), 7, p.intervals,
                                                          p.limits.total_time_s)])
    runs = run_starts(p, env.sqp, X)
    assert runs[0].message == "Optimization terminated successfully"
    assert p.evaluate(runs[0].x).max_violation[0] <= 1e-9
    assert len({r.message for r in runs}) >= 2



def test_the_first_slsqp_run_of_a_process_repeats_bit_for_bit():
    """scipy.optimize loads at the first SLSQP run; loaded inside the one-thread BLAS limit, its BLAS went
    unlimited and the first run of a fresh process differed from the second in the last bits."""
    import subprocess
    import sys

    code = ("import alcpso, numpy as np; env = alcpso.load(); p = alcpso.TimeJerkProblem.from_environment(env, "
            "k_t=0.5); a = alcpso.solve(p, 'sqp', env).h; b = alcpso.solve(p, 'sqp', env).h; "
            "print(np.array_equal(a, b))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "True", out.stderr
