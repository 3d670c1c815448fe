"""The joint ranges as a limit family: an exact check (against dense sampling), exact smooth rows, sufficient
NLP rows with exact derivatives, every solver path holding them; read from [limits] or a URDF; the IK of a
redundant arm kept inside them, a non-redundant one stopped with one line."""

from dataclasses import replace

import numpy as np
import pytest
from scipy import sparse

from alcpso.base import resources
from alcpso.base.errors import InputError
from alcpso.solvers import largescale, solve
from alcpso.task import environment, problems
from alcpso.task.problem import TimeJerkProblem


def ranged(problem, pad=0.5, **changes):
    """The problem with ranges ``pad`` degrees beyond its plan points' span (tight: the overshoot binds)."""
    W = problem.waypoints
    lim = replace(problem.limits, position_deg=tuple(zip(W.min(axis=1) - pad, W.max(axis=1) + pad)), **changes)
    return TimeJerkProblem(W, lim, problem.alpha, problem.k_t)


@pytest.fixture(scope="module")
def paper():
    env = environment.load()
    return env, ranged(TimeJerkProblem.from_environment(env, k_t=0.5))


def test_the_check_is_the_extreme_of_the_spline_sampled_densely(paper):
    _, p = paper
    H = np.random.default_rng(1).uniform(2.0, 12.0, (6, p.intervals))
    g = p.evaluate(H).g[:, [p.constraint_names.index(f"position[q{j + 1}]") for j in range(3)]]
    lo, hi = np.array(p.limits.position_deg).T
    for row, h in zip(g, H):
        t, s = p.trajectory(h).sample(20000.0)
        q = s["position"]
        sampled = np.maximum(q.max(axis=0) - hi, lo - q.min(axis=0))
        assert np.all(sampled <= row + 1e-12) and np.allclose(sampled, row, atol=1e-5), (sampled, row)


def test_the_smooth_rows_have_their_exact_jacobian(paper):
    _, p = paper
    for seed in (1, 2, 3):
        h = np.random.default_rng(seed).uniform(2.0, 12.0, p.intervals)
        s = p.smooth(h, jacobian=True)
        eps = 1e-6
        fd = np.stack([(p.smooth(h + eps * e).c[0] - p.smooth(h - eps * e).c[0]) / (2 * eps)
                       for e in np.eye(h.size)], axis=1)
        assert np.allclose(s.dc[0], fd, rtol=1e-5, atol=1e-7)


def test_the_nlp_rows_have_exact_derivatives(paper):
    pytest.importorskip("casadi")
    _, p = paper
    nlp = largescale.Nlp(p, 1e-9)
    rng = np.random.default_rng(3)
    x = nlp.x0(p.uniform_start() * rng.uniform(0.7, 1.3, p.intervals)) * rng.uniform(0.9, 1.1, nlp.nx)
    lam = rng.normal(size=nlp.ng)
    eps, E = 1e-6, np.eye(nlp.nx) * 1e-6

    def jacobian(y):
        return sparse.csc_matrix((nlp.jacobian(y), nlp.jac_row, nlp.jac_colind), shape=(nlp.ng, nlp.nx)).toarray()

    fd = np.array([(nlp.constraints(x + e) - nlp.constraints(x - e)) / (2 * eps) for e in E]).T
    assert np.allclose(jacobian(x), fd, rtol=1e-5, atol=1e-6)
    grad = [(jacobian(x + e).T @ lam - jacobian(x - e).T @ lam) / (2 * eps) for e in E]
    H = sparse.csc_matrix((nlp.hessian(x, 0.0, lam), nlp.hess_row, nlp.hess_colind), shape=(nlp.nx, nlp.nx)).toarray()
    assert np.allclose(H + np.triu(H, 1).T, np.array(grad), rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("method", ["sqp", "recommended", "penalty"])
def test_every_solver_holds_the_ranges_at_1khz(paper, method):
    env, p = paper
    free = TimeJerkProblem(p.waypoints, replace(p.limits, position_deg=None), p.alpha, p.k_t)
    r, unranged = solve(p, method, env, seed=1), solve(free, method, env, seed=1)
    assert p.evaluate(unranged.h).max_violation[0] > 1e-3            # the ranges bind on this task
    assert r.max_violation <= 1e-7 and r.objective > unranged.objective
    t, s = p.trajectory(r.h).sample(1000.0)
    lo, hi = np.array(p.limits.position_deg).T
    assert np.all(s["position"] <= hi + 1e-9) and np.all(s["position"] >= lo - 1e-9)


def test_the_large_scale_hull_is_polished_to_the_dense_optimum(paper):
    pytest.importorskip("casadi")
    env, p = paper
    r, ref = solve(p, "recommended", env, seed=1), solve(p, "sqp", env, seed=1)
    assert "exact joint-range rows" in r.message
    assert abs(r.objective - ref.objective) <= 1e-8 * ref.objective


def test_wide_ranges_add_no_rows_and_change_nothing():
    """A joint that cannot reach its range within its velocity and acceleration limits gets a check, no rows."""
    p = TimeJerkProblem.from_environment(problems.task("random_6x10"), k_t=0.5)
    wide = ranged(p, pad=1e4)
    h = p.uniform_start()
    assert wide.smooth(h).c.shape == p.smooth(h).c.shape
    assert wide.constraint_names[-6:] == [f"position[q{j + 1}]" for j in range(6)]
    assert solve(wide, "sqp", None, seed=1).h.tolist() == solve(p, "sqp", None, seed=1).h.tolist()


def test_ranges_in_limits_are_checked(tmp_path):
    text = resources.data("problems", "random_6x10.toml").read_text()

    def load(value):
        f = tmp_path / "t.toml"
        f.write_text(text.replace("[limits]\n", f"[limits]\nposition_deg = {value}\n", 1))
        return environment.load(f)

    assert load(str([[-90.0, 90.0]] * 6)).limits.position_deg[0] == (-90.0, 90.0)
    assert load(str([[-90, "inf"]] * 6).replace("'inf'", "inf")).limits.bounded_joints == tuple(range(6))
    for bad, said in [("[[1, 2]]", "must be 6 pairs"), (str([[2, 1]] * 6), "not below upper"),
                      (str([[0, 0]] * 6), "not below upper"), (str([["a", 1]] * 6), "not two numbers"),
                      ('"robot"', "needs a [robot] with model = \"urdf\"")]:
        with pytest.raises(InputError, match="position_deg") as e:
            load(bad)
        assert said in str(e.value)


def _panda(tmp_path, old, new, **ik):
    urdf = resources.data("robots", "panda_inertial.urdf").read_text()
    tight = urdf.replace(old, new, 1)
    assert tight != urdf
    (tmp_path / "panda.urdf").write_text(tight)
    text = resources.data("problems", "panda_rectangle.toml").read_text()
    text = text.replace('urdf = "../robots/panda_inertial.urdf"', f'urdf = "{tmp_path / "panda.urdf"}"')
    for key, value in ik.items():
        text = text.replace("[ik]\n", f"[ik]\n{key} = {value}\n", 1)
    (tmp_path / "task.toml").write_text(text)
    return tmp_path / "task.toml"


def test_a_urdf_arms_ranges_are_read_and_a_bad_one_refused(tmp_path):
    pytest.importorskip("pinocchio")
    env = problems.task("panda_rectangle")
    assert env.limits.position_deg[0] == pytest.approx((-166.0031, 166.0031), abs=1e-3)
    with pytest.raises(InputError, match="panda_joint1.*not a range"):
        environment.load(_panda(tmp_path, 'lower="-2.8973" upper="2.8973"', 'lower="0.5" upper="0.5"'))


@pytest.mark.slow
def test_a_redundant_arms_ik_stays_inside_a_tight_range(tmp_path, capsys):
    """Joint 1 of the Panda held within +-5.7 deg (its URDF says +-166): the null space keeps the IK inside
    and the plan holds the range at 1 kHz; without the null-space push the IK leaves it, and says so."""
    pytest.importorskip("pinocchio")
    import json

    from alcpso import cli

    tight = ('lower="-2.8973" upper="2.8973"', 'lower="-0.1" upper="0.1"')
    code = cli.main(["solve", "--env", str(_panda(tmp_path, *tight)), "--json", "--csv", str(tmp_path / "q.csv")])
    out, err = capsys.readouterr()
    d = json.loads(out)
    assert code == 0 and d["joint_ranges"]["met"] is True, err
    q1 = np.loadtxt(tmp_path / "q.csv", delimiter=",", skiprows=1, usecols=1)
    assert np.abs(q1).max() <= np.rad2deg(0.1) + 1e-9
    code = cli.main(["solve", "--env", str(_panda(tmp_path, *tight, range_gain=0.0))])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "joint 'panda_joint1'" in err[0] and "[-5.73, 5.73] deg" in err[0], err


def test_a_plan_point_outside_its_range_is_refused_before_any_solve(paper):
    _, p = paper
    W = p.waypoints.copy()
    lim = replace(p.limits, position_deg=((W[0].min() + 1.0, 90.0),) + p.limits.position_deg[1:])
    with pytest.raises(InputError, match=r"plan point \d+ of joint 1 is .* outside its range"):
        TimeJerkProblem(W, lim, p.alpha, p.k_t)
