"""The problem suite (data/problems) and random tasks: every file loads, random tasks are pure functions of
their seed, feasible at the uniform start and tight at the optimum; the best-known table covers the suite."""

import json

import numpy as np
import pytest

from alcpso.base.errors import InputError
from alcpso.solvers.space import scale_range
from alcpso.task import environment, problems
from alcpso.task.problem import TimeJerkProblem
from alcpso.task.waypoints import plan_points


def test_every_suite_file_is_a_complete_environment_with_its_source_on_top():
    names = [p.stem for p in problems.suite()]
    assert {"paper", "circle_13", "circle_25", "circle_49", "five_joint"} <= set(names)
    for path in problems.suite():
        assert path.read_text().startswith("# "), path.name
        env = environment.load(path)
        p = TimeJerkProblem.from_environment(env)
        assert p.intervals >= 3 and p.evaluate(p.uniform_start()).max_violation[0] <= 1e-9


def test_the_paper_task_is_the_embedded_one_and_the_circles_come_from_the_ik():
    paper, embedded = problems.task("paper"), environment.load()
    assert paper.waypoints == embedded.waypoints and paper.limits == embedded.limits
    for points in (13, 25, 49):
        env = problems.task(f"circle_{points}")
        assert env.waypoints.source == "ik" and plan_points(env).shape == (3, points)
    with pytest.raises(InputError, match="unknown suite task"):
        problems.task("nope")


def test_random_task_is_a_pure_function_of_its_arguments():
    a, b = problems.random_task(5, 8, seed=3), problems.random_task(5, 8, seed=3)
    assert a.waypoints == b.waypoints and a.limits == b.limits and a.objective == b.objective
    c = problems.random_task(5, 8, seed=4)
    assert c.waypoints != a.waypoints
    assert np.asarray(a.waypoints.joints_deg).shape == (5, 8)
    for joints, points in ((0, 5), (3, 1), (2.5, 4)):
        with pytest.raises(InputError):
            problems.random_task(joints, points, seed=0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_task_is_feasible_at_the_uniform_start_and_tight(seed):
    env = problems.random_task(4, 10, seed=seed)
    p = TimeJerkProblem.from_environment(env, k_t=1.0)
    u = p.uniform_start()
    assert p.evaluate(u).max_violation[0] == 0.0
    s_min, s_max = scale_range(p, u[None, :])
    # The uniform shape must be slowed below 1 s per interval (the nominal) to meet the limits, and
    # may be sped up from T_m: a time-optimal run is held by the kinematic limits, not by T_m.
    assert 0.5 < s_min[0] < 1.0 and s_max[0] == pytest.approx(1.0)
    nominal = u / 2.0
    assert p.evaluate(nominal).max_violation[0] > 0


def test_a_random_task_file_round_trips_through_toml(tmp_path):
    raw = problems.random_raw(3, 6, seed=9)
    path = tmp_path / "t.toml"
    path.write_text(problems.to_toml(raw, "a comment\nsecond line"))
    assert path.read_text().startswith("# a comment\n# second line\n")
    env = environment.load(path)
    assert env.waypoints == problems.random_task(3, 6, seed=9).waypoints
    assert env.limits == problems.random_task(3, 6, seed=9).limits


def test_best_known_covers_every_suite_task_and_weighting_and_is_feasible():
    bk = problems.best_known_objectives()
    rows = {(r["task"], float(r["k_t"])): r for r in problems.read_best_known_rows()}
    for path in problems.suite():
        env = problems.task(path.stem)
        for k_t in (1.0, 0.5, 0.0):
            assert (path.stem, k_t) in bk
            p = TimeJerkProblem.from_environment(env, k_t=k_t)
            h = np.array(json.loads(rows[(path.stem, k_t)]["h"]))
            e = p.evaluate(h)
            assert e.max_violation[0] <= 1e-4
            assert e.objective[0] == pytest.approx(bk[(path.stem, k_t)], rel=1e-9)


def test_dense_tasks_are_left_out_of_the_suite_unless_asked_and_have_certified_best_known_values():
    dense = set(problems.DENSE)
    assert not dense & {p.stem for p in problems.suite()}
    assert dense <= {p.stem for p in problems.suite(dense=True)}
    rows = {(r["task"], float(r["k_t"])): r for r in problems.read_best_known_rows()}
    for name in ("circle_193", "random_6x200"):         # the two smaller ones, re-judged exactly here
        env = problems.task(name)
        for k_t in (1.0, 0.5, 0.0):
            p = TimeJerkProblem.from_environment(env, k_t=k_t)
            e = p.evaluate(np.array(json.loads(rows[(name, k_t)]["h"]))[None])
            assert e.max_violation[0] <= 1e-7
            assert e.objective[0] == pytest.approx(float(rows[(name, k_t)]["objective"]), rel=1e-9)
    assert all((name, k) in rows for name in dense for k in (1.0, 0.5, 0.0))
