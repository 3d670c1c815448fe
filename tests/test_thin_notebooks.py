"""The runs and figures behind notebooks 12-14 on tiny inputs: each table's columns, one number of it
recomputed independently of the function that made it, and every figure a matplotlib Figure."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from alcpso import TimeJerkProblem, study
from alcpso.solvers import solve
from alcpso.task import accuracy, environment, problems


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def is_figure(fig) -> bool:
    from matplotlib.figure import Figure

    return isinstance(fig, Figure)


# ---------------------------------------------------------------------------------------------
# 14_scaling


def random_task(n):
    return problems.random_task(3, n - 1, seed=1)


def test_scaling_rows_are_the_exact_evaluation_of_each_solve():
    from alcpso.report import scaling
    from alcpso.study.scaling import COLUMNS, solvers_at

    lines = []
    table = study.scaling_study({"random": random_task}, [4], k_t=0.5, sqp_max=4, progress=lines.append)
    assert tuple(table.columns) == COLUMNS
    has_casadi = "CasADi + IPOPT (sampled)" in set(table["solver"])
    assert list(table["solver"]) == solvers_at(4, 4, has_casadi) and (table["n"] == 4).all()
    assert len(lines) == len(table) and lines[-1].startswith(f"scaling [{len(table)}/{len(table)}] random n=4")
    env = random_task(4)
    p = TimeJerkProblem.from_environment(env, k_t=0.5)
    for solver, h in (("recommended", solve(p, env=env).h), ("sqp", solve(p, "sqp", env).h)):
        e = p.evaluate(h[None])
        row = table[table["solver"] == solver].iloc[0]
        assert row["f"] == pytest.approx(float(e.objective[0]), rel=1e-12)
        assert row["max violation"] == pytest.approx(float(e.max_violation[0]), abs=1e-12)
        assert row["wall [s]"] > 0
    assert is_figure(scaling.figure(table, 0.5))


def test_scaling_leaves_sqp_out_above_sqp_max():
    table = study.scaling_study({"random": random_task}, [5], sqp_max=4)
    assert "sqp" not in set(table["solver"]) and "recommended" in set(table["solver"])


# ---------------------------------------------------------------------------------------------
# 13_tolerance


@pytest.fixture(scope="module")
def tolerance_run():
    envs = {"circle": problems.task("circle_13")}
    lines = []
    table, runs = study.tolerance_study(envs, [5.0], ["adaptive", "uniform"], k_t=0.5, progress=lines.append)
    return envs, table, runs, lines


def test_tolerance_rows_meet_D_and_agree_with_their_refinement(tolerance_run):
    from alcpso.study.tolerance import COLUMNS

    envs, table, runs, lines = tolerance_run
    assert tuple(table.reset_index().columns) == COLUMNS
    assert list(table.index) == [("circle", 5.0, "adaptive"), ("circle", 5.0, "uniform")]
    assert [line for line in lines if line.startswith("tolerance [")][-1].startswith("tolerance [2/2] circle")
    for placement in ("adaptive", "uniform"):
        row, r = table.loc[("circle", 5.0, placement)], runs["circle", 5.0, placement]
        assert row["met"] and row["max deviation [mm]"] <= 5.0
        assert (row["plan points"], row["rounds"]) == (r.plan_points, len(r.rounds))
        # the deviation measured again, from the final plan's own trajectory and task
        task = environment.with_deviation(envs["circle"], 5.0).with_plan_points(r.plan_points)
        problem = TimeJerkProblem.from_environment(task, k_t=0.5, waypoints=r.problem.waypoints)
        dev = accuracy.from_environment(task, problem.trajectory(r.result.h))
        assert row["max deviation [mm]"] == pytest.approx(dev.max_mm, rel=1e-9)
        assert row["total time [s]"] == pytest.approx(float(np.sum(r.result.h)), rel=1e-12)


def test_tolerance_table_and_figures(tolerance_run):
    from alcpso.report import tolerance

    envs, table, runs, _ = tolerance_run
    side = tolerance.placement_table(table)
    assert list(side.columns) == ["adaptive", "uniform", "adaptive / uniform"]
    assert side.at[("circle", 5.0), "adaptive / uniform"] == pytest.approx(
        runs["circle", 5.0, "adaptive"].plan_points / runs["circle", 5.0, "uniform"].plan_points)
    assert is_figure(tolerance.figure(table))
    assert is_figure(tolerance.paths_figure(envs, runs, 5.0, ["adaptive", "uniform"]))


def test_tolerance_study_of_nothing_is_an_empty_table():
    table, runs = study.tolerance_study({}, [1.0], ["adaptive"])
    assert table.empty and runs == {} and list(table.index.names) == ["task", "D [mm]", "placement"]


# ---------------------------------------------------------------------------------------------
# 12_dynamics: MuJoCo on the UR5 with its inertias and payload, 5 plan points, without its torque limits
# (SQP solves in a blink) and with a small jerk weight alpha (the motions last seconds, not a minute)


@pytest.fixture(scope="module")
def ur5():
    pytest.importorskip("pinocchio")
    pytest.importorskip("mujoco")
    env = problems.task("ur5_torque")
    return env.with_changes(limits=replace(env.limits, torque_nm=None),
                            objective=replace(env.objective, alpha=1e-5)).with_plan_points(5)


def test_vibration_rows_from_their_runs(ur5):
    from alcpso.peers import simulation
    from alcpso.report import dynamics

    lines = []
    runs, rows = simulation.vibration(ur5, [0.5, 0.2], "sqp", None, window_s=0.2, progress=lines.append)
    assert list(runs) == [0.5, 0.2] and [r["K_T"] for r in rows] == [0.5, 0.2]
    assert lines[-1].startswith("vibration [2/2] K_T = 0.2")
    table = dynamics.vibration_table(rows)
    assert list(table.index) == ["kt_0.5", "kt_0.2"] and table.index.name == "weighting"
    assert list(table.columns) == ["K_T", "total time (s)", "jerk integral", "feasible", "peak deflection (mm)",
                                   "residual rms (mm)", "max tracking error (deg)"]
    for label, kt in (("kt_0.5", 0.5), ("kt_0.2", 0.2)):
        run = runs[kt]
        after = (run.times > run.duration) & (run.times <= run.duration + 0.2 + 1e-12)
        d = run.deflection[after]
        assert table.at[label, "residual rms (mm)"] == pytest.approx(np.sqrt((d ** 2).sum(axis=1).mean()), rel=1e-12)
        assert table.at[label, "total time (s)"] == pytest.approx(run.duration, rel=1e-12)
        moving = run.times <= run.duration
        assert table.at[label, "max tracking error (deg)"] == pytest.approx(
            np.abs(run.actual - run.desired)[moving].max(), rel=1e-12)
    assert table.at["kt_0.2", "jerk integral"] < table.at["kt_0.5", "jerk integral"]
    assert is_figure(dynamics.vibration_figure(runs, table))


def test_tracking_table_and_figure(ur5):
    from alcpso.peers import simulation
    from alcpso.report import dynamics

    problem = TimeJerkProblem.from_environment(ur5, k_t=0.5)
    trajectory = problem.trajectory(solve(problem, "sqp", ur5).h)
    run = simulation.simulate(trajectory, ur5.robot, "rnea", 10.0, settle_s=0.0)
    gap = simulation.inverse_gap(trajectory, ur5.robot, rate_hz=200.0)
    table = dynamics.tracking_table(run, gap)
    assert list(table.index) == [f"q{j + 1}" for j in range(6)] and table.index.name == "joint"
    assert list(table.columns) == ["max |error| (deg)", "rms error (deg)", "peak |planned tau| (N m)",
                                   "max |applied - planned| (N m)", "rms applied - planned (N m)",
                                   "max |mj_inverse - RNEA| (N m)"]
    np.testing.assert_allclose(table["max |error| (deg)"], np.abs(run.actual - run.desired).max(axis=0), rtol=1e-12)
    np.testing.assert_array_equal(table["max |mj_inverse - RNEA| (N m)"], gap)
    assert is_figure(dynamics.tracking_figure(run))


# ---------------------------------------------------------------------------------------------
# 15_robot


def test_robot_tables_and_figures_follow_from_their_plans():
    pytest.importorskip("pinocchio")
    from alcpso import load
    from alcpso.report import robot

    env, why = robot.robot_task(load(), "ur5_polyline")
    assert env.robot.model == "urdf" and "not a URDF arm" in why
    assert robot.robot_task(env, None) == (env, None)
    names = [f"j{k}" for k in range(6)]
    limits = robot.limits_table(env, names)
    assert np.allclose(limits["V (rad/s)"], np.deg2rad(env.limits.velocity_deg_s))
    runs = {}
    for k in (1.0, 0.0):
        p = TimeJerkProblem.from_environment(env, k_t=k)
        runs[k] = (p, solve(p, "sqp", env, seed=1))
    table = robot.sweep_table(runs, names, rate_hz=200.0)
    p, r = runs[1.0]
    assert table.at["1", "total time (s)"] == r.total_time and table.at["0", "total time (s)"] > r.total_time
    _, s = p.trajectory(r.h).sample(200.0)
    lo, hi = np.asarray(env.limits.position_deg).T
    assert table.at["1", "least range margin (deg)"] == pytest.approx(np.minimum(hi - s["position"],
                                                                                 s["position"] - lo).min())
    assert is_figure(robot.sweep_figure(table))
    assert is_figure(robot.ranges_figure({"plan": p.trajectory(r.h)}, env, names, samples=50))
