"""The MuJoCo physics check (alcpso.peers.simulation): MuJoCo's own inverse dynamics of its own reading of the
URDF against our RNEA, a slow trajectory tracked to small error with the exact feed-forward, the same
bits from the same inputs, one clear error for a model without inertias, and the flexible payload
that starts at rest in its equilibrium."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("mujoco")

from alcpso.base import resources
from alcpso.base.errors import InputError
from alcpso.models.trajectory import Trajectory
from alcpso.peers import simulation
from alcpso.schema import Robot
from alcpso.task import problems

START = [0.0, -90.0, 90.0, -90.0, -90.0, 0.0]


ROBOT = problems.task("ur5_torque").robot      # UR5 with inertias, a 3 kg payload, gravity


def robot(**changes) -> Robot:
    return replace(ROBOT, **changes)


def slow(duration: float = 1.5) -> Trajectory:
    """Rest to rest over 20-30 degrees in every joint: a natural cubic spline through three points."""
    q0 = np.array(START)
    W = np.stack([q0, q0 + [10, 15, -10, 12, 8, 20], q0 + [20, 30, -20, 25, 15, 40]], axis=1)
    from scipy.interpolate import CubicSpline

    t = np.linspace(0.0, duration, W.shape[1])
    cs = CubicSpline(t, W.T, bc_type="clamped")
    c = np.asarray(cs.c)
    positions = np.concatenate([c[3], cs(t[-1])[None]], axis=0).T
    h = np.diff(t)
    accelerations = np.concatenate([2.0 * c[1], (6.0 * c[0, -1] * h[-1] + 2.0 * c[1, -1])[None]], axis=0).T
    return Trajectory(t, positions, accelerations, c.copy())


def test_mujoco_inverse_dynamics_equals_our_rnea():
    gap = simulation.inverse_gap(slow(), robot(), rate_hz=200.0)
    # N m, the torques tens of N m: 1e-9 relative (the payload carries the 1e-9 kg m² MuJoCo needs)
    assert gap.max() < 1e-8


def test_slow_trajectory_tracked_to_small_error_with_exact_feed_forward():
    run = simulation.simulate(slow(), robot(), "rnea", settle_s=0.2)
    track = run.tracking()
    assert track["max"].max() < 0.1                 # deg (measured: about 0.005)
    assert np.abs(run.planned).max() > 10.0         # the arm works against gravity: not a trivial run
    gap = run.torque_gap()
    assert gap["max"].max() < 0.05 * np.abs(run.planned).max()
    blind = simulation.simulate(slow(), robot(), "rnea", bandwidth_hz=2.0, settle_s=0.0)
    assert blind.tracking()["max"].max() > track["max"].max()     # the gains matter: not a test that can't fail


def test_same_inputs_same_bits():
    a = simulation.simulate(slow(0.5), robot(), "mujoco", settle_s=0.1, flexible=simulation.Flexible())
    b = simulation.simulate(slow(0.5), robot(), "mujoco", settle_s=0.1, flexible=simulation.Flexible())
    for name in ("actual", "applied", "deflection"):
        assert np.array_equal(getattr(a, name), getattr(b, name))


def test_flexible_payload_starts_at_rest_and_rings_after_a_fast_motion():
    still = simulation.simulate(slow(0.5), robot(), settle_s=0.0, flexible=simulation.Flexible())
    assert np.linalg.norm(still.deflection[0]) < 1e-9
    run = simulation.simulate(slow(0.4), robot(), settle_s=1.0, flexible=simulation.Flexible(4.0, 0.02))
    calm = simulation.simulate(slow(3.0), robot(), settle_s=1.0, flexible=simulation.Flexible(4.0, 0.02))
    assert run.residual_mm(1.0) > 10 * calm.residual_mm(1.0) > 0


def test_a_model_without_inertias_is_one_clear_error():
    bare = robot(urdf=str(resources.data("robots", "ur5.urdf")), payload_kg=0.0)
    with pytest.raises(InputError, match=r"has no mass") as e:
        simulation.simulate(slow(), bare)
    assert "\n" not in str(e.value)
    with pytest.raises(InputError, match="feed_forward"):
        simulation.simulate(slow(), robot(), "exact")
    with pytest.raises(InputError, match="payload_kg"):
        simulation.build(robot(payload_kg=0.0), simulation.Flexible())


def test_an_unstable_simulation_is_one_clear_error_and_no_log_file(tmp_path, monkeypatch):
    """A loop far too stiff for a 1 ms step diverges: MuJoCo printed "Nan, Inf or huge value in QACC",
    reset itself and the run went on into tables of 1e5 degrees. It stops with one line instead, and
    MuJoCo's MUJOCO_LOG.TXT is not left in the working folder."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError, match=r"MuJoCo's simulation became unstable at t = [\d.e-]+ s .*garbage"):
        simulation.simulate(slow(), robot(), "rnea", bandwidth_hz=5e3, settle_s=0.0)
    assert list(tmp_path.iterdir()) == []
    simulation.simulate(slow(0.5), robot(), "rnea", settle_s=0.0)      # the next run is not affected


def test_the_physics_runs_on_the_shipped_task_when_the_environments_arm_has_no_inertias():
    """make reproduce on the paper's planar arm printed "no physics check" and wrote no figure: the check
    now runs the shipped ur5_torque instead, and says so; an arm with inertias runs itself."""
    import alcpso

    task, said = simulation.physics_task(alcpso.load(), "ur5_torque")
    assert task.robot.model == "urdf" and "no physics check" in said and "ur5_torque" in said
    ur5 = problems.task("ur5_torque")
    assert simulation.physics_task(ur5, "ur5_torque") == (ur5, None)
    task, said = simulation.physics_task(alcpso.load(), None)
    assert task is None and said.endswith("has none") or "no physics check" in said
