"""The recommended solver: the default of solve() and of `alcpso solve`, feasible and within 0.1 % of the
best-known optimum on every suite task at a small budget, repeatable bit for bit; `--method alcpso`
stays the paper's algorithm."""

import json
from dataclasses import replace

import numpy as np
import pytest

from alcpso.base.errors import InputError
from alcpso.solvers import DEFAULT_METHOD, METHODS, solve
from alcpso.solvers.recommended import distinct_best, polish_count
from alcpso.task import environment, problems
from alcpso.task.problem import TimeJerkProblem

SMALL = {"pool": 16, "polish": 1}


def small(env):
    return env.with_changes(recommended=replace(env.recommended, **SMALL))


@pytest.mark.parametrize("name", [p.stem for p in problems.suite()])
def test_feasible_and_within_a_tenth_of_a_percent_of_the_best_known_on_every_suite_task(name):
    env = small(problems.task(name))
    bk = problems.best_known_objectives()
    for k_t in (1.0, 0.5, 0.0):
        r = solve(TimeJerkProblem.from_environment(env, k_t=k_t), env=env, seed=1)
        assert r.method == "recommended" and r.feasible and r.max_violation <= 1e-4
        assert r.objective <= bk[(name, k_t)] * (1 + 1e-3), (k_t, r.objective, bk[(name, k_t)])


def test_same_seed_same_h_bit_for_bit():
    env = small(problems.task("five_joint"))
    p = TimeJerkProblem.from_environment(env, k_t=0.5)
    a, b = solve(p, "recommended", env, seed=3), solve(p, "recommended", env, seed=3)
    assert np.array_equal(a.h, b.h) and a.nfev == b.nfev


def test_it_is_the_default_and_alcpso_stays_the_papers():
    assert DEFAULT_METHOD == "recommended" and METHODS[0] == "recommended" and "alcpso" in METHODS
    env = environment.load()
    e = env.with_changes(alcpso=replace(env.alcpso, k_max=10, nu_max=2))
    p = TimeJerkProblem.from_environment(e, k_t=0.5)
    assert solve(p, env=small(e), seed=1).method == "recommended"
    r = solve(p, "alcpso", e, seed=1)
    assert r.method == "alcpso" and r.message.startswith("ALCPSO")


def test_cli_solve_without_method_runs_the_recommended_solver(cli):
    code, out, err = cli("solve", "--kt", "1", "--json")
    assert code == 0, err
    res = json.loads(out)
    assert res["method"] == "recommended" and res["feasible"]
    assert res["objective"] == pytest.approx(problems.best_known_objectives()[("paper", 1.0)], rel=1e-4)
    code, out, _ = cli("solve", "--kt", "0.5", "--method", "alcpso", "--json")
    assert code == 0 and json.loads(out)["method"] == "alcpso"


def test_fewer_polishes_on_long_tasks_and_distinct_picks():
    s = environment.load().recommended
    assert polish_count(s, 8) == s.polish and polish_count(s, 10_000) == 1
    H = np.array([[1.0, 1.0, 1.0, 1.0], [1.0, 1.02, 1.0, 1.0], [3.0, 1.0, 1.0, 1.0], [3.0, 1.0, 1.01, 1.0],
                  [1.0, 1.0, 1.0, 3.0]])
    key = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    assert distinct_best(H, key, 3, 0.25).tolist() == [2, 4]     # 0 and 1: uniform shape; 3 ~ 2


@pytest.mark.parametrize("key, value, message", [("pool", 0, "pool must be >= 1"),
                                                 ("distinct", -1.0, "distinct must be > 0"),
                                                 ("polish", "three", "polish must be a whole number")])
def test_bad_settings_name_the_key(key, value, message):
    raw = {"waypoints": {"joints_deg": [[0.0, 1.0, 2.0]]},
           "limits": {"velocity_deg_s": 1.0, "acceleration_deg_s2": 1.0, "jerk_deg_s3": 1.0, "total_time_s": 10.0},
           "objective": {"alpha": 1.0, "k_t": 0.5}, "recommended": {key: value}}
    with pytest.raises(InputError, match=rf"\[recommended\] {message}"):
        environment.from_dict(raw)
