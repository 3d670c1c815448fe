"""The torque family of the problem on the suite's torque-limited UR5: every 1 kHz sample within the
limits, the limits binding at K_T = 1, never faster than without them; the outputs that carry torques;
the bad inputs of the keys."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from alcpso.base.errors import InputError
from alcpso.cli import main
from alcpso.models import samples
from alcpso.models.dynamics import along
from alcpso.solvers import solve
from alcpso.task import environment, problems
from alcpso.task.problem import TimeJerkProblem


@pytest.fixture(scope="module")
def task():
    env = problems.task("ur5_torque")
    return env, TimeJerkProblem.from_environment(env, k_t=1.0)


@pytest.fixture(scope="module")
def solved(task):
    env, p = task
    free = replace(p, limits=replace(p.limits, torque_nm=None))
    return solve(p, env=env, seed=1), solve(free, env=env, seed=1)


def test_every_1khz_sample_within_the_torque_limits_and_they_bind(task, solved):
    env, p = task
    r, free = solved
    assert r.feasible and free.feasible
    t, s = p.trajectory(r.h).sample(1000.0)
    ratio = np.abs(along(p.dynamics, s)).max(axis=0) / np.asarray(p.limits.torque_nm)
    assert ratio.max() <= 1.0
    assert ratio.max() >= 0.99                       # binding: the time is set by a torque
    t, s = p.trajectory(free.h).sample(1000.0)
    assert (np.abs(along(p.dynamics, s)).max(axis=0) / np.asarray(p.limits.torque_nm)).max() > 1.0
    assert r.total_time >= free.total_time


def test_the_torque_rows_have_exact_derivatives(task):
    _, p = task
    h = p.uniform_start() * np.random.default_rng(3).uniform(0.1, 0.5, p.intervals)
    q = replace(p, k_e=1e-3)
    s = q.smooth(h, jacobian=True)
    eps = 1e-6
    for k in range(p.intervals):
        d = np.zeros(p.intervals)
        d[k] = eps
        hi, lo = q.smooth(h + d), q.smooth(h - d)
        np.testing.assert_allclose(s.dc[0, :, k], (hi.c - lo.c)[0] / (2 * eps), atol=1e-6)
        np.testing.assert_allclose(s.df[0, k], (hi.f - lo.f)[0] / (2 * eps), rtol=1e-6)


def test_energy_is_the_integral_of_the_squared_torques(task, solved):
    _, p = task
    r, _ = solved
    t, s = p.trajectory(r.h).sample(1000.0)
    tau = along(p.dynamics, s)
    dense = np.trapezoid((tau * tau).sum(axis=1), t)
    assert r.energy == pytest.approx(dense, rel=0.02)
    e = replace(p, k_e=0.5).evaluate(r.h)
    assert e.objective[0] == pytest.approx(r.objective + 0.5 * r.energy, rel=1e-12)


def test_csv_has_torque_columns(task, solved, tmp_path):
    env, p = task
    r, _ = solved
    t, s = samples.write_csv(tmp_path / "t.csv", p.trajectory(r.h), 500.0, p.dynamics)
    header = (tmp_path / "t.csv").read_text().splitlines()[0].split(",")
    assert header[-6:] == [f"tau{j}" for j in range(1, 7)]
    check = samples.check_samples(t, s, p.limits)
    assert "torque" in check.ratio and check.ratio["torque"].max() <= 1.0


def urdf_env(**changes):
    raw = {"robot": {"model": "urdf", "urdf": "../robots/ur5_inertial.urdf", "base_link": "base_link",
                     "tip_link": "tool0", "start_deg": [0.0, -90.0, 90.0, -90.0, -90.0, 0.0]},
           "waypoints": {"joints_deg": [[0.0, 10.0]] * 6},
           "limits": {"velocity_deg_s": 90.0, "acceleration_deg_s2": 360.0, "jerk_deg_s3": 1800.0,
                      "total_time_s": 60.0, "torque_nm": [40.0] * 6},
           "objective": {"alpha": 100.0, "k_t": [1.0]}}
    for key, value in changes.items():
        section, name = key.split("__")
        raw[section][name] = value
    return raw


@pytest.mark.parametrize("key, value, said", [
    ("limits__torque_nm", [40.0, -1.0, 40.0, 40.0, 40.0, 40.0], "torque_nm[1] must be > 0"),
    ("limits__torque_nm", [40.0, float("nan"), 40.0, 40.0, 40.0, 40.0], "torque_nm[1] must be finite"),
    ("robot__gravity_m_s2", [0.0, -9.81], "gravity_m_s2 needs 3 values"),
    ("robot__payload_kg", -2.0, "payload_kg must be >= 0"),
    ("robot__payload_kg", 1e12, "payload_kg must be at most 10000 kg, got 1e+12"),
    ("robot__gravity_m_s2", [0.0, 0.0, -1e12], "gravity_m_s2 has magnitude 1e+12 m/s², more than 100"),
    ("robot__payload_com_mm", [0.0, 0.0, 1e9], "payload_com_mm must be within 10000 mm of the tip"),
])
def test_bad_dynamics_keys_name_the_key(key, value, said):
    folder = problems.suite()[0].parent
    with pytest.raises(InputError, match=re.escape(said)):
        environment.from_dict(urdf_env(**{"robot__payload_kg": 1.0, key: value}), file=folder / "x.toml")


def test_a_payload_without_its_mass_or_without_inertias_is_refused(tmp_path):
    folder = problems.suite()[0].parent
    raw = urdf_env()
    raw["robot"].pop("payload_kg", None)
    raw["robot"]["payload_com_mm"] = [0.0, 0.0, 50.0]
    with pytest.raises(InputError, match=re.escape("payload_com_mm places a payload; give its mass, payload_kg")):
        environment.from_dict(raw, file=folder / "x.toml")
    bare = urdf_env(robot__urdf="../robots/ur5.urdf", robot__payload_kg=1.0)     # the UR5 without inertias
    raw = {k: v for k, v in bare.items()}
    raw["limits"] = {k: v for k, v in raw["limits"].items() if k != "torque_nm"}
    with pytest.raises(InputError, match=r"\[robot\] payload_kg is for the torques of an arm with inertias, "
                                         r"and ur5.urdf has no <inertial>"):
        environment.from_dict(raw, file=folder / "x.toml")


def test_torque_limits_on_a_planar_arm_are_refused():
    raw = {"robot": {"link_lengths_mm": [1.0, 1.0], "start_deg": [0.0, 0.0]},
           "waypoints": {"joints_deg": [[0.0, 10.0]] * 2},
           "limits": {"velocity_deg_s": 9.0, "acceleration_deg_s2": 9.0, "jerk_deg_s3": 9.0,
                      "total_time_s": 60.0, "torque_nm": [4.0, 4.0]},
           "objective": {"alpha": 1.0, "k_t": [1.0]}}
    with pytest.raises(InputError, match="torque_nm needs a \\[robot\\] with inertias"):
        environment.from_dict(raw)


@pytest.mark.parametrize("refine", [[], ["--deviation-mm", "1"]])
def test_a_limit_below_the_gravity_torque_exits_3_naming_joint_and_plan_point(tmp_path, capsys, refine):
    """Known before any solve, also when refining (it ran six infeasible rounds and blamed jerk)."""
    folder = problems.suite()[0].parent
    text = (folder / "ur5_torque.toml").read_text().replace(
        "torque_nm = [40.0, 36.0, 32.0, 12.0, 12.0, 12.0]", "torque_nm = [40.0, 20.0, 32.0, 12.0, 12.0, 12.0]")
    text = text.replace('"../robots/', f'"{folder.parent / "robots"}/')
    env = tmp_path / "static.toml"
    env.write_text(text)
    out = tmp_path / "never.csv"
    assert main(["solve", "--env", str(env), "--kt", "1", "--csv", str(out), *refine]) == 3
    err = capsys.readouterr().err
    said = [line for line in err.splitlines() if line.startswith("alcpso:")]
    assert len(said) == 1 and "plan point 1" in said[0] and "joint 2" in said[0] and not out.exists(), err
