"""Solvers: CPSO on known functions, the augmented-Lagrange core on a textbook problem, ALCPSO,
the interior penalty and SQP on the paper's problem and on another arm. Budgets are small to stay fast."""

from dataclasses import replace

import numpy as np
import pytest

from alcpso.base.errors import InputError
from alcpso.schema import Limits
from alcpso.solvers import FEASIBILITY_TOL, METHODS, solve
from alcpso.solvers.alcpso import alcpso, augmented_lagrange, lagrangian
from alcpso.solvers.cpso import constriction, cpso
from alcpso.solvers.penalty import barrier, interior_penalty
from alcpso.solvers.space import FeasibleSampler, box, scale_range, simplex_sampler
from alcpso.solvers.sqp import multistart, sqp
from alcpso.task.environment import load
from alcpso.task.problem import TimeJerkProblem

TABLE2 = {1.0: 84.4568, 0.8: 106.508, 0.5: 81.7840, 0.2: 41.1919, 0.0: 6.783}
# multi-start SQP, 64 starts, seed 2017 (benchmarks/quality.py prints them again)
BEST_KNOWN = {1.0: 79.77030, 0.8: 103.61618, 0.5: 81.58167, 0.2: 41.11459, 0.0: 6.68830}


@pytest.fixture(scope="module")
def env():
    return load()


def paper(env, k_t):
    return TimeJerkProblem.from_environment(env, k_t=k_t)


def small(settings, **changes):
    return replace(settings, **changes)


# ------------------------------------------------------------------------------------- CPSO

def test_constriction_factor_is_the_papers():
    assert constriction(2.05, 2.05) == pytest.approx(0.72984, abs=1e-5)
    with pytest.raises(ValueError):
        constriction(2.0, 2.0)


def test_cpso_finds_the_minimum_of_a_shifted_sphere_and_rosenbrock():
    centre = np.array([1.0, -2.0, 3.0, 0.5, -0.5])
    sw = cpso(lambda X: ((X - centre) ** 2).sum(axis=1), np.full(5, -5.0), np.full(5, 10.0),
              particles=40, iterations=300, rng=np.random.default_rng(1))
    assert sw.value < 1e-10 and np.allclose(sw.x, centre, atol=1e-5)

    def ros(X):
        return 100 * (X[:, 1] - X[:, 0] ** 2) ** 2 + (1 - X[:, 0]) ** 2

    sw = cpso(ros, np.full(2, -2.0), np.full(2, 2.0), particles=40, iterations=300, rng=np.random.default_rng(2))
    assert np.allclose(sw.x, [1.0, 1.0], atol=1e-3)


@pytest.mark.parametrize("edge", ["absorb", "reflect", "clamp"])
def test_cpso_one_call_per_iteration_and_never_leaves_the_box(edge):
    lo, hi = np.array([0.0, 1.0, -1.0]), np.array([1.0, 2.0, 0.0])
    calls = []

    def F(X):
        calls.append(X.copy())
        return -X.sum(axis=1)                      # optimum on the corner hi: pushes particles out

    sw = cpso(F, lo, hi, particles=7, iterations=30, rng=np.random.default_rng(0), edge=edge, velocity0=1.0)
    assert len(calls) == 31 and all(X.shape == (7, 3) for X in calls)
    allX = np.concatenate(calls)
    assert np.all(allX >= lo) and np.all(allX <= hi)
    assert sw.nfev == 7 * 31 and sw.best_value.shape == (30,)
    assert np.all(np.diff(sw.best_value) <= 0)    # the global best never gets worse


def test_cpso_uses_only_the_generator_passed_in():
    def F(X):
        return (X ** 2).sum(axis=1)

    np.random.seed(0)
    a = cpso(F, -np.ones(4), np.ones(4), particles=10, iterations=20, rng=np.random.default_rng(5))
    np.random.seed(1)
    b = cpso(F, -np.ones(4), np.ones(4), particles=10, iterations=20, rng=np.random.default_rng(5))
    assert np.array_equal(a.x, b.x)


# ------------------------------------------------------------------- augmented Lagrange core

def test_lagrangian_is_the_quadratic_exterior_penalty_at_lambda_zero():
    f = np.array([1.0, 2.0])
    g = np.array([[0.5, -1.0], [-0.1, -0.2]])
    L = lagrangian(f, g, np.zeros(2), np.full(2, 10.0))
    assert np.allclose(L, [1.0 + 10 * 0.25, 2.0])


def test_augmented_lagrange_solves_a_textbook_problem(env):
    """min x^2 + y^2 s.t. x + y >= 1: optimum (1/2, 1/2), f = 1/2, multiplier 1."""
    def evaluate(X):
        return (X ** 2).sum(axis=1), (1.0 - X.sum(axis=1))[:, None]

    out = augmented_lagrange(evaluate, np.full(2, -2.0), np.full(2, 2.0), env.alcpso, np.random.default_rng(0))
    assert out.converged
    assert abs(out.f - 0.5) <= 1e-4 and max(out.g.max(), 0.0) <= 1e-4
    assert np.allclose(out.x, 0.5, atol=1e-3)
    assert out.history.multipliers[-1][0] == pytest.approx(1.0, abs=0.05)


# ------------------------------------------------------------------- ALCPSO, paper's problem

def test_alcpso_small_budget_beats_table2(env):
    s = small(env.alcpso, k_max=50, nu_max=20)
    r = alcpso(paper(env, 0.5), s, seed=3)
    assert r.feasible and r.max_violation <= FEASIBILITY_TOL
    assert r.objective <= TABLE2[0.5]
    h = r.history
    assert h.best_objective.shape == h.best_penalised.shape == h.max_violation.shape == (r.nit,)
    assert h.multipliers.shape == h.penalties.shape == (r.nit // 50, 10)


def test_alcpso_paper_settings_k_t_1(env):
    r = alcpso(paper(env, 1.0), env.alcpso, seed=env.seeds.default)
    assert r.feasible and r.objective <= TABLE2[1.0]
    assert r.objective <= BEST_KNOWN[1.0] * 1.002
    assert r.total_time < 26.7                      # the paper's 28.15 s is not the minimum


def test_same_seed_same_h_other_seed_other_h(env):
    s = small(env.alcpso, k_max=20, nu_max=3)
    p = paper(env, 0.8)
    a, b, c = alcpso(p, s, seed=11), alcpso(p, s, seed=11), alcpso(p, s, seed=12)
    assert np.array_equal(a.h, b.h) and a.objective == b.objective
    assert not np.array_equal(a.h, c.h)


def test_infeasible_time_limit_is_reported_with_the_constraint(env):
    lim = env.limits
    p = TimeJerkProblem(paper(env, 1.0).waypoints, Limits(lim.velocity_deg_s, lim.acceleration_deg_s2,
                                                          lim.jerk_deg_s3, 5.0), 100.0, 1.0)
    r = alcpso(p, small(env.alcpso, k_max=20, nu_max=5), seed=0)
    assert not r.feasible
    assert r.worst_constraint in p.constraint_names and r.worst_constraint in r.message
    assert "no feasible point" in r.message
    q = interior_penalty(p, small(env.penalty, k_max=10, nu_max=3), seed=0)
    assert not q.feasible and "no strictly feasible" in q.message and q.worst_constraint in q.message


@pytest.mark.parametrize("section, key, value, match", [
    ("alcpso", "edge", "bounce", "edge must be one of"),
    ("penalty", "edge", "bounce", "edge must be one of"),
    ("alcpso", "init", "grid", "init must be one of"),
    ("alcpso", "c1", 1.0, "c1 \\+ c2 must exceed 4"),
    ("penalty", "c2", 1.9, "c1 \\+ c2 must exceed 4"),
    ("alcpso", "lo_fraction", 1.5, "lo_fraction must be < 1"),
    ("sqp", "lo_fraction", 1.0, "lo_fraction must be < 1"),
    ("penalty", "shrink", 1.0, "shrink must be < 1"),
])
def test_bad_settings_fail_when_the_environment_loads(section, key, value, match):
    """A choice or a value that makes a formula undefined is found at load, before any solver runs."""
    with pytest.raises(InputError, match=f"\\[{section}\\] {match}"):
        load(None, {section: {key: value}})


# ------------------------------------------------------------------------ interior penalty

def test_barrier_is_infinite_outside():
    L = barrier(np.array([1.0, 1.0]), np.array([[-1.0, -np.e], [0.0, -1.0]]), 2.0)
    assert L[0] == pytest.approx(1.0 - 2.0 * 1.0) and L[1] == np.inf


def test_feasible_sampler_draws_strictly_feasible_points(env):
    p = paper(env, 1.0)
    X = FeasibleSampler(p, env.penalty.lo_fraction)(np.random.default_rng(0), 200)
    assert np.all(p.evaluate(X).g < 0)
    lo, hi = box(p, env.penalty.lo_fraction)
    assert np.all(X >= lo) and np.all(X <= hi)
    s_min, s_max = scale_range(p, p.uniform_start()[None, :])
    e = p.evaluate(p.uniform_start()[None, :] * s_min[:, None])
    assert e.g[0, :-1].max() == pytest.approx(0.0, abs=1e-9)   # s_min puts a kinematic limit on its bound


def test_interior_penalty_small_budget_is_feasible_and_beats_table3(env):
    r = interior_penalty(paper(env, 0.0), small(env.penalty, k_max=50), seed=0)
    assert r.feasible and r.objective < 14.2223     # paper's Table 3, K_T = 0


# ----------------------------------------------------------------------------------- SQP

@pytest.mark.parametrize("k_t", [1.0, 0.0])
def test_sqp_from_uniform_start_is_feasible_and_near_best_known(env, k_t):
    r = sqp(paper(env, k_t), env.sqp)
    assert r.feasible and r.method == "sqp" and r.seed is None
    assert r.objective == pytest.approx(BEST_KNOWN[k_t], rel=1e-3)
    h = r.history.best_objective                    # start and every iterate SLSQP reported
    assert 2 <= h.size <= r.nit + 1 and h[-1] == pytest.approx(r.objective, rel=1e-9)


def test_multistart_is_no_worse_than_its_uniform_start(env):
    p = paper(env, 0.8)
    m = multistart(p, small(env.sqp, starts=3), seed=0)
    assert m.feasible and m.objective <= sqp(p, env.sqp).objective + 1e-9


# -------------------------------------------------------------------- another problem, dispatch

def other_problem(k_t):
    """5 joints, 12 plan points, per-joint limits, its own T_m; default settings unchanged."""
    k = np.arange(12)
    amp, ph = np.array([25.0, 40.0, 15.0, 30.0, 60.0]), np.array([0.0, 1.0, 2.0, 0.5, 1.5])
    c, freq = np.array([10.0, -30.0, 45.0, 0.0, -15.0]), np.array([1, 1, 2, 1, 3])
    W = np.round(c[:, None] + amp[:, None] * np.sin(2 * np.pi * k / 11 * freq[:, None] + ph[:, None]), 2)
    lim = Limits(velocity_deg_s=(8.0, 6.0, 10.0, 12.0, 15.0), acceleration_deg_s2=(6.0, 5.0, 8.0, 10.0, 12.0),
                 jerk_deg_s3=(10.0, 8.0, 12.0, 15.0, 20.0), total_time_s=100.0)
    return TimeJerkProblem(W, lim, 100.0, k_t)


def test_another_arm_with_default_settings(env):
    p = other_problem(0.5)
    ref = sqp(p, env.sqp)
    r = alcpso(p, env.alcpso, seed=0)
    assert ref.feasible and r.feasible
    assert r.objective <= ref.objective * 1.005


def test_feasible_sampler_spreads_where_random_directions_fail(env):
    p = other_problem(0.5)
    rng = np.random.default_rng(0)
    D = simplex_sampler(p, env.penalty.lo_fraction)(rng, 200)
    s_min, s_max = scale_range(p, D)
    assert np.mean(s_min < s_max) < 0.05                # almost no random direction can be scaled in
    X = FeasibleSampler(p, env.penalty.lo_fraction)(rng, 200)
    assert np.all(p.evaluate(X).g < 0)
    shape = X / X.sum(axis=1, keepdims=True)            # directions, not all pulled onto the uniform one
    assert np.ptp(shape, axis=0).min() > 0.1 / p.intervals


def test_interior_penalty_on_another_arm(env):
    r = interior_penalty(other_problem(0.0), small(env.penalty, k_max=30, nu_max=3), seed=0)
    assert r.feasible and "no strictly feasible" not in r.message


@pytest.mark.parametrize("method", METHODS)
def test_solve_dispatches_every_method(env, method):
    e = env.with_changes(alcpso=small(env.alcpso, k_max=10, nu_max=2),
                         penalty=small(env.penalty, k_max=10, nu_max=2), sqp=small(env.sqp, starts=2))
    r = solve(paper(env, 0.5), method, e, seed=1)
    assert r.method == method and r.h.shape == (8,) and r.nfev > 0
    assert set(r.record()) >= {"method", "k_t", "alpha", "seed", "h", "objective", "feasible", "nit", "nfev", "wall_s"}


def test_options_change_the_methods_settings_as_the_environment_would(env):
    p = paper(env, 0.5)
    by_env = solve(p, "multistart", env.with_changes(sqp=small(env.sqp, starts=2)), seed=3)
    by_dict = solve(p, "multistart", env, seed=3, options={"starts": 2})
    by_object = solve(p, "multistart", seed=3, options=small(env.sqp, starts=2))
    assert by_env.record() | {"wall_s": 0} == by_dict.record() | {"wall_s": 0} == by_object.record() | {"wall_s": 0}
    with pytest.raises(InputError, match=r"^options: .*\[sqp\].*'start'"):
        solve(p, "sqp", options={"start": 2})
    with pytest.raises(InputError, match=r"^options: .*starts"):
        solve(p, "sqp", options={"starts": -1})
    with pytest.raises(InputError, match="options: the settings of 'sqp' are a SQPSettings"):
        solve(p, "sqp", options=env.alcpso)


def test_a_result_answers_to_scipys_names(env):
    import alcpso

    r = alcpso.solve(paper(env, 0.5), "sqp", env)
    assert isinstance(r, alcpso.Result)
    assert r.x is r.h and r.fun == r.objective and r.success is r.feasible is True and r.status == 0
    assert (r.nit, r.nfev, r.message) == (r.record()["nit"], r.record()["nfev"], r.record()["message"])
    tight = paper(env.with_changes(limits=replace(env.limits, total_time_s=1.0)), 0.5)
    bad = alcpso.solve(tight, "sqp", env)
    assert (bad.success, bad.status) == (False, 1) and "no feasible point" in bad.message


def test_solve_refuses_what_is_not_a_problem_or_not_one_h(env):
    with pytest.raises(InputError, match="^problem must be an alcpso.TimeJerkProblem"):
        solve(None, "sqp", env)
    p = paper(env, 0.5)
    with pytest.raises(InputError, match=r"^x0 must be one h of the problem's 8 intervals, .* got shape \(2, 8\)"):
        solve(p, "sqp", env, x0=np.ones((2, 8)))
    assert solve(p, "sqp", env, x0=np.full(8, 7.5)).feasible
