"""The peers of notebook 10_controller against closed forms, and the controller's file at 1 kHz sampled
against every limit.

Closed forms derived here: a rest-to-rest motion of distance D under |v| <= V, |a| <= A, |jerk| <= J
takes, with t_j the time to build up acceleration,
- V and A reached (V J >= A², D >= V (V/A + A/J)):  T = D/V + V/A + A/J;
- A reached, V not (V J >= A², 2 A³/J² <= D < V (V/A + A/J)): D = A (t_j + t_a)(2 t_j + t_a) with
  t_j = A/J gives t_a = (-3 t_j + sqrt(t_j² + 4 D/A)) / 2 and T = 2 (2 t_j + t_a);
- V reached, A not (V J < A², D >= 2 V sqrt(V/J)):  T = D/V + 2 sqrt(V/J);
- neither: four jerk phases of t_j = (D / 2J)^(1/3), T = 4 t_j.
A straight joint-space line q0 + s Δ, s in [0, 1], under velocity and acceleration limits only, is
bang-coast-bang in s with ṡ <= v = min V_j/|Δ_j| and s̈ <= a = min A_j/|Δ_j|: T = 1/v + v/a when
v²/a <= 1, else 2 sqrt(1/a).
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest

from alcpso.base.errors import InputError
from alcpso.models.samples import KINDS, check_samples, check_trajectory
from alcpso.peers import controllers
from alcpso.schema import Limits
from alcpso.solvers import FEASIBILITY_TOL
from alcpso.task.waypoints import plan_points

ruckig = pytest.importorskip("ruckig")
toppra = pytest.importorskip("toppra")


def t_min(D: float, V: float, A: float, J: float) -> float:
    D = abs(D)
    if V * J >= A * A:
        if D >= V * (V / A + A / J):
            return D / V + V / A + A / J
        tj = A / J
        if D >= 2 * A ** 3 / J ** 2:
            ta = (-3 * tj + math.sqrt(tj * tj + 4 * D / A)) / 2
            return 2 * (2 * tj + ta)
        return 4 * (D / (2 * J)) ** (1 / 3)
    tj = math.sqrt(V / J)
    if D >= 2 * V * tj:
        return D / V + 2 * tj
    return 4 * (D / (2 * J)) ** (1 / 3)


def limits(N, v=3.0, a=3.0, j=5.0):
    return Limits((v,) * N, (a,) * N, (j,) * N, 60.0)


def within(check, rel):
    return all(check.ratio[k].max() <= 1 + rel for k in KINDS)


@pytest.mark.parametrize("D, V, A, J, case", [
    (10.0, 3.0, 3.0, 5.0, "V and A reached"),
    (-10.0, 3.0, 3.0, 5.0, "V and A reached, backwards"),
    (3.0, 3.0, 3.0, 5.0, "A reached, V not"),
    (5.0, 1.0, 3.0, 5.0, "V reached, A not"),
    (1.0, 3.0, 3.0, 5.0, "neither"),
])
def test_ruckig_one_motion_is_the_closed_form(D, V, A, J, case):
    traj = controllers.ruckig_trajectory([[0.0, D]], Limits((V,), (A,), (J,), 60.0))
    assert traj.duration == pytest.approx(t_min(D, V, A, J), rel=1e-9), case
    check = check_trajectory(traj, Limits((V,), (A,), (J,), 60.0), 2000.0)
    assert within(check, 1e-9)
    assert traj(traj.duration)[0] == pytest.approx(D, abs=1e-12)


def test_ruckig_stops_at_every_plan_point_in_the_slowest_joints_time(env):
    W = plan_points(env)
    traj = controllers.ruckig_trajectory(W, env.limits)
    V, A, J = (np.asarray(x) for x in (env.limits.velocity_deg_s, env.limits.acceleration_deg_s2,
                                         env.limits.jerk_deg_s3))
    segments = [max(t_min(W[j, k + 1] - W[j, k], V[j], A[j], J[j]) for j in range(W.shape[0]))
                for k in range(W.shape[1] - 1)]
    np.testing.assert_allclose(np.diff(traj.plan_times), segments, rtol=1e-9)
    np.testing.assert_allclose(traj(traj.plan_times), W.T, atol=1e-9)
    np.testing.assert_allclose(traj(traj.plan_times, 1), 0.0, atol=1e-9)
    np.testing.assert_allclose(traj(traj.plan_times, 2), 0.0, atol=1e-9)
    assert within(check_trajectory(traj, env.limits, 1000.0), 1e-9)


@pytest.mark.parametrize("sync", ["time", "phase"])
def test_ruckig_pieces_are_ruckigs_own_trajectory(env, rng, sync):
    """Our piecewise cubic against ruckig's at_time, for the first motion of the paper's plan points."""
    W = plan_points(env)[:, :2]
    ours = controllers.ruckig_trajectory(W, env.limits, sync)
    N = W.shape[0]
    inp = ruckig.InputParameter(N)
    inp.current_position, inp.target_position = W[:, 0].tolist(), W[:, 1].tolist()
    inp.max_velocity = list(env.limits.velocity_deg_s)
    inp.max_acceleration = list(env.limits.acceleration_deg_s2)
    inp.max_jerk = list(env.limits.jerk_deg_s3)
    inp.synchronization = ruckig.Synchronization.Time if sync == "time" else ruckig.Synchronization.Phase
    theirs = ruckig.Trajectory(N)
    ruckig.Ruckig(N).calculate(inp, theirs)
    assert ours.duration == pytest.approx(theirs.duration, rel=1e-12)
    for t in rng.uniform(0.0, theirs.duration, 50):
        p, v, a = theirs.at_time(t)
        np.testing.assert_allclose(ours(t), p, atol=1e-9)
        np.testing.assert_allclose(ours(t, 1), v, atol=1e-9)
        np.testing.assert_allclose(ours(t, 2), a, atol=1e-9)


def test_toppra_straight_line_is_bang_coast_bang():
    delta = np.array([10.0, -4.0])
    lim = Limits((3.0, 3.0), (3.0, 3.0), (5.0, 5.0), 60.0)
    v, a = min(3.0 / abs(delta)), min(3.0 / abs(delta))
    expected = 1 / v + v / a if v * v / a <= 1 else 2 * math.sqrt(1 / a)
    for output in ("spline", "const_accel"):
        traj = controllers.toppra_trajectory(np.stack([np.zeros(2), delta], axis=1), lim, output)
        assert traj.duration == pytest.approx(expected, rel=1e-5)


def test_toppra_keeps_velocity_and_acceleration_at_its_grid_and_nearly_between(env):
    """Its limits hold at the gridpoints (solver tolerance); between them the excess falls as 1/grid²."""
    W = plan_points(env)
    excess = []
    for grid in (250, 1000):
        traj = controllers.toppra_trajectory(W, env.limits, "const_accel", grid=grid)
        r = traj.trajectory
        V, A = np.asarray(env.limits.velocity_deg_s), np.asarray(env.limits.acceleration_deg_s2)
        assert (np.abs(r(r.times, 1)) <= V * (1 + 1e-5)).all()
        assert (np.abs(r(r.times[:-1], 2)) <= A * (1 + 1e-5)).all()          # each segment's start
        assert (np.abs(r(r.times[1:] - 1e-9, 2)) <= A * (1 + 1e-5)).all()    # and its end
        check = check_trajectory(traj, env.limits, 1000.0)
        excess.append(max(check.ratio["velocity"].max(), check.ratio["acceleration"].max()) - 1)
        np.testing.assert_allclose(traj(traj.plan_times), W.T, atol=1e-9)    # through every plan point
    assert excess[0] < 3e-3 and excess[1] < 3e-4 and excess[1] < excess[0] / 8


def test_retimed_path_is_toppras_const_accel_with_its_jerk(env, rng):
    """RetimedPath (vectorised, with jerk) gives toppra's own ParametrizeConstAccel values."""
    from toppra.parametrizer import ParametrizeConstAccel

    W = plan_points(env)
    traj = controllers.toppra_trajectory(W, env.limits, "const_accel", grid=200).trajectory
    path, _ = controllers.toppra_path(W)
    theirs = ParametrizeConstAccel(path, traj.gridpoints, traj.sd)
    t = rng.uniform(0.0, traj.duration, 200)
    for order in (0, 1, 2):
        np.testing.assert_allclose(traj(t, order), theirs(t, order), atol=1e-9)
    # jerk inside a segment: the acceleration's central difference
    i = rng.integers(0, len(traj.times) - 1, 50)
    mid = 0.5 * (traj.times[i] + traj.times[i + 1])
    step = 1e-3 * np.diff(traj.times)[i][:, None]
    fd = (traj(mid + step[:, 0], 2) - traj(mid - step[:, 0], 2)) / (2 * step)
    np.testing.assert_allclose(traj(mid, 3), fd, rtol=1e-5, atol=1e-6)


def test_check_samples_sees_an_acceleration_step():
    t = np.arange(11) / 10.0
    a = np.where(t < 0.5, 0.0, 1.0)[:, None]
    s = {"velocity": np.zeros((11, 1)), "acceleration": a, "jerk": np.zeros((11, 1))}
    check = check_samples(t, s, Limits((1.0,), (2.0,), (5.0,), 60.0))
    assert check.peak["jerk"][0] == pytest.approx(10.0) and check.worst == "jerk[q1]" and check.exceeded()


def test_a_missing_extra_is_one_line_naming_it(env, monkeypatch):
    from alcpso.report import controller

    monkeypatch.setitem(sys.modules, "ruckig", None)          # import ruckig now raises ImportError
    with pytest.raises(InputError, match=r'pip install "alcpso\[controller\]"'):
        controllers.ruckig_trajectory([[0.0, 1.0]], limits(1))
    monkeypatch.setattr(controllers, "available", lambda: {"ruckig": False, "toppra": True})
    lines = []
    peers = controller.peer_trajectories(plan_points(env), env.limits, grid=50, log=lines.append)
    assert list(peers) == ["toppra", "toppra, const. accel"]
    assert lines == ['ruckig is not installed, so its rows are left out: pip install "alcpso[controller]"']


def test_bad_plan_points_are_one_line():
    with pytest.raises(InputError, match="plan points 2 and 3 are equal"):
        controllers.toppra_trajectory([[0.0, 1.0, 1.0, 2.0]], limits(1))
    with pytest.raises(InputError, match="limits are given for 2 joints"):
        controllers.ruckig_trajectory([[0.0, 1.0]], limits(2))
    with pytest.raises(InputError, match="output must be"):
        controllers.toppra_trajectory([[0.0, 1.0]], limits(1), output="fast")


# ---------------------------------------------------------------------------------------------
# the controller's file: alcpso solve --csv OUT --rate 1000


def read(path):
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    header = open(path).readline().strip().split(",")
    return data, header


@pytest.mark.parametrize("method, slack", [("sqp", 1e-8), ("alcpso", None)])
def test_solve_csv_at_1khz_no_sample_exceeds_a_limit(cli, tmp_path, env, method, slack):
    """Read back independently: 1 ms apart, every |v|, |a|, |jerk| and every change of a per ms within
    the limits (SQP: to the file's 12 digits; ALCPSO: within its feasibility tolerance, in the limit's own unit)."""
    out = tmp_path / "traj.csv"
    code, stdout, err = cli("solve", "--method", method, "--kt", "1", "--csv", out, "--rate", "1000", "--json")
    assert code == 0, err
    data, header = read(out)
    N = env.joints
    assert header == ["t"] + [f"{n}{j + 1}" for j in range(N) for n in ("q", "v", "a", "jerk")]
    t = data[:, 0]
    np.testing.assert_allclose(np.diff(t)[:-1], 1e-3, rtol=1e-9)
    r = json.loads(stdout)
    assert t[-1] == pytest.approx(r["total_time"], abs=1e-9)
    col = {name: data[:, [header.index(f"{name}{j + 1}") for j in range(N)]] for name in ("q", "v", "a", "jerk")}
    W = plan_points(env)
    np.testing.assert_allclose(col["q"][0], W[:, 0], atol=1e-9)
    np.testing.assert_allclose(col["q"][-1], W[:, -1], atol=1e-9)
    np.testing.assert_allclose(col["v"][[0, -1]], 0.0, atol=1e-9)
    dt = np.diff(t)[:, None]
    # the file is one trajectory: positions integrate the velocities (trapezoid, O(dt^2 jerk))
    np.testing.assert_allclose(np.diff(col["q"], axis=0), dt * (col["v"][1:] + col["v"][:-1]) / 2, atol=1e-6)
    bounds = {"v": env.limits.velocity_deg_s, "a": env.limits.acceleration_deg_s2, "jerk": env.limits.jerk_deg_s3}
    over = {k: (np.abs(col[k]) - np.asarray(b)).max() for k, b in bounds.items()}
    over["da/dt"] = (np.abs(np.diff(col["a"], axis=0)) / dt - np.asarray(bounds["jerk"])).max()
    if slack is not None:
        assert all(o <= slack * max(map(max, bounds.values())) for o in over.values()), over
    else:
        assert all(o <= FEASIBILITY_TOL for o in over.values()), over
        assert r["max_violation"] <= FEASIBILITY_TOL
    assert r["csv_check"]["samples"] == len(t) and r["csv_check"]["rate_hz"] == 1000.0
    J = np.asarray(bounds["jerk"])
    worst = max((np.abs(col["v"]).max(0) / np.asarray(bounds["v"])).max(),
                (np.abs(col["a"]).max(0) / np.asarray(bounds["a"])).max(),
                (np.maximum(np.abs(col["jerk"]).max(0), (np.abs(np.diff(col["a"], axis=0)) / dt).max(0)) / J).max())
    assert r["csv_check"]["worst_ratio"] == pytest.approx(worst, rel=1e-6)


def test_comparison_table_and_a_joint_space_task(env, tmp_path):
    from alcpso import TimeJerkProblem
    from alcpso.report import controller
    from alcpso.task import environment

    p = TimeJerkProblem.from_environment(env)
    ours = p.trajectory(p.uniform_start())
    peers = controller.peer_trajectories(p.waypoints, env.limits, grid=100, log=lambda s: None)
    table = controller.comparison_table({"initial": ours, **peers}, env, rate_hz=200.0)
    assert list(table.index) == ["initial", *controller.PEERS]
    assert table.at["initial", "total time (s)"] == 60.0
    assert table.at["ruckig", "stops at plan points"] and not table.at["toppra", "stops at plan points"]
    assert (table["deviation max (mm)"] > table["deviation rms (mm)"]).all()
    assert controller.deviation_note(env) is None
    raw = environment._read(environment.default_path())
    joint_only = environment.from_dict({k: raw[k] for k in ("waypoints", "limits", "objective")}, source="joints")
    t2 = controller.comparison_table({"initial": ours}, joint_only, rate_hz=200.0)
    assert not any(c.startswith("deviation") for c in t2.columns)
    assert "do not apply" in controller.deviation_note(joint_only)


# the planar 4-link arm's plan points on its line (alcpso ik --env data/problems/planar4_line.toml): their
# chord lengths sum to 0.9999999999999998 of their total, which toppra refused as the grid's end
PLANAR4_LINE = [
    [20.0, 10.920617198638732, 2.708368156424787, -5.027868544132247, -12.483854236375493,
     -19.76281732314524, -26.907303624756743, -33.9079827997256, -40.70499631470897],
    [29.999999999999996, 35.507691919635, 39.784435751717936, 43.15114976090523, 45.728148883304385,
     47.545279240529425, 48.58535857331586, 48.81089037182401, 48.18821115521602],
    [29.999999999999996, 38.28579586864131, 45.351236186406204, 51.57211925827511, 57.10488376960818,
     61.9998768029328, 66.24145121205449, 69.76703261312511, 72.48197169901053],
    [20.0, 23.87705471054228, 27.121318357028212, 29.941698631500167, 32.43469001429361,
     34.646347877889426, 36.593842838068745, 38.27433004211089, 39.66924756581066],
]


def test_toppra_path_parameter_ends_exactly_at_one():
    path, s = controllers.toppra_path(PLANAR4_LINE)
    assert s[0] == 0.0 and s[-1] == 1.0 and tuple(path.path_interval) == (0.0, 1.0)
    traj = controllers.toppra_trajectory(PLANAR4_LINE, limits(4, 20.0, 40.0, 60.0), grid=100)
    np.testing.assert_allclose(traj(traj.plan_times), np.asarray(PLANAR4_LINE).T, atol=1e-9)


@pytest.mark.slow  # the UR5 IK and 1 kHz RNEA: about 3.5 s
def test_toppra_with_torque_limits_1khz_samples_within_them():
    """toppra's JointTorqueConstraint with our RNEA on the suite's torque-limited UR5: the 1 kHz samples
    stay within the limits up to toppra's own discretisation (it holds them at its gridpoints only;
    measured: 1.0004 at a grid of 1000, 1.004 at 100), and the limits cost time."""
    pytest.importorskip("pinocchio")
    from alcpso.models.dynamics import along
    from alcpso.task import problems
    from alcpso.task.problem import TimeJerkProblem

    env = problems.task("ur5_torque")
    p = TimeJerkProblem.from_environment(env, k_t=1.0)
    limit = np.asarray(env.limits.torque_nm)
    free = controllers.toppra_trajectory(p.waypoints, env.limits, grid=100)
    held = controllers.toppra_trajectory(p.waypoints, env.limits, grid=100, dynamics=p.dynamics,
                                         torque_nm=env.limits.torque_nm)
    ratio = {}
    for name, traj in (("free", free), ("held", held)):
        _, s = traj.sample(1000.0)
        ratio[name] = (np.abs(along(p.dynamics, s)).max(axis=0) / limit).max()
    assert ratio["free"] > 1.2                     # without the constraint the shoulder exceeds its limit
    assert 0.99 <= ratio["held"] <= 1.01           # binding, overshoot between gridpoints at most 1 %
    assert held.duration > free.duration
    with pytest.raises(InputError, match="dynamics and torque_nm go together"):
        controllers.toppra_trajectory(p.waypoints, env.limits, grid=100, torque_nm=env.limits.torque_nm)
