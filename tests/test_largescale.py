"""The large-scale path of the recommended solver (IPOPT on the sparse formulation): the same optimum as
SLSQP on small tasks, exactly feasible, repeatable; the SLSQP fallback without casadi; the memory refusal
and the progress line."""

from dataclasses import replace

import numpy as np
import pytest
from scipy import sparse

from alcpso.base import memory
from alcpso.base.errors import InputError
from alcpso.solvers import ipopt, largescale, solve
from alcpso.task import problems
from alcpso.task.problem import TimeJerkProblem

pytest.importorskip("casadi")


def forced(name, large_intervals=3):
    """A suite task whose recommended solve takes the large-scale path at any size."""
    env = problems.task(name)
    return env.with_changes(recommended=replace(env.recommended, large_intervals=large_intervals))


def slsqp_only(env, **changes):
    """The task with the recommended solver's SLSQP path at every size (the reference of its large path)."""
    return env.with_changes(recommended=replace(env.recommended, large_intervals=10**9, **changes))


@pytest.mark.parametrize("name", ["circle_25", "random_6x25", "five_joint"])
def test_same_optimum_as_slsqp_and_exactly_feasible(name):
    env = problems.task(name)
    for k_t in (1.0, 0.5, 0.0):
        p = TimeJerkProblem.from_environment(env, k_t=k_t)
        a = largescale.run(p)
        ref = solve(p, "recommended", slsqp_only(env, pool=16, polish=1), seed=1)
        assert ref.message.startswith("recommended: SLSQP")
        assert a.max_violation <= 1e-7 and p.evaluate(a.h[None]).max_violation[0] <= 1e-7
        assert abs(a.objective - ref.objective) <= 1e-6 * abs(ref.objective), (k_t, a.objective, ref.objective)


def test_recommended_takes_the_large_path_from_its_size_and_repeats_bit_for_bit():
    env = forced("circle_25")
    p = TimeJerkProblem.from_environment(env, k_t=1.0)
    a, b = solve(p, env=env, seed=1), solve(p, env=env, seed=2)
    assert a.message.startswith("recommended: large-scale path") and a.max_violation <= 1e-7
    assert np.array_equal(a.h, b.h)


def test_without_casadi_the_slsqp_path_runs_and_one_line_says_what_to_install(monkeypatch):
    monkeypatch.setattr(largescale, "available", lambda: False)
    env = forced("paper")
    p = TimeJerkProblem.from_environment(env, k_t=1.0)
    lines = []
    from alcpso.solvers.recommended import recommended

    r = recommended(p, env.recommended, env.sqp, seed=1, say=lines.append)
    assert r.message.startswith("recommended: SLSQP") and r.feasible
    assert len(lines) == 1 and 'pip install "alcpso[dense]"' in lines[0]
    ref = solve(p, env=slsqp_only(problems.task("paper")), seed=1)
    assert np.array_equal(r.h, ref.h)


def test_an_answer_outside_the_limits_falls_back_to_slsqp(monkeypatch):
    env = forced("paper")
    p = TimeJerkProblem.from_environment(env, k_t=1.0)
    real = largescale.run

    def outside(*args, **kwargs):
        a = real(*args, **kwargs)
        return replace(a, h=a.h * 0.9, max_violation=1.0)

    monkeypatch.setattr(largescale, "run", outside)
    r = solve(p, env=env, seed=1)
    assert r.message.startswith("recommended: SLSQP") and r.max_violation <= 1e-7


def test_a_task_too_big_for_memory_is_refused_before_any_work(monkeypatch):
    monkeypatch.setattr(memory, "available_memory", lambda: 8 * 2**30)
    with pytest.raises(InputError, match=r"100000 intervals x 6 joints\) on the large-scale solver would need "
                                         r"about 17 GiB of memory, more than the 4 GiB at hand"):
        largescale.check_memory(100_000, 6)
    largescale.check_memory(100, 6)
    monkeypatch.setattr(memory, "available_memory", lambda: 10**6)
    monkeypatch.setattr(largescale, "Nlp", None)            # any work would fail differently
    p = TimeJerkProblem.from_environment(problems.task("paper"), k_t=1.0)
    with pytest.raises(InputError, match="would need about"):
        largescale.run(p)


def test_a_long_solve_prints_progress_lines(monkeypatch):
    monkeypatch.setattr(largescale, "PROGRESS_S", 0.0)
    lines = []
    p = TimeJerkProblem.from_environment(problems.task("circle_25"), k_t=1.0)
    a = largescale.run(p, say=lines.append)
    assert len(lines) == a.iterations + a.starts             # IPOPT calls back once per iteration and at the start
    assert lines[-1].startswith(f"large-scale: iteration {len(lines)}, f = ")
    assert float(lines[-1].split("f = ")[1].split(",")[0]) == pytest.approx(a.objective, rel=1e-5)


def test_the_casadi_peer_is_rejudged_exactly_and_its_samples_miss_the_velocity_peaks():
    from alcpso import peers

    p = TimeJerkProblem.from_environment(problems.task("circle_49"), k_t=1.0)
    h, nit, note = peers.casadi_ipopt(p)
    e = p.evaluate(h[None])
    ours = largescale.run(p)
    assert note.startswith("IPOPT Solve_Succeeded") and nit > 0
    # Sampled at 10 points per interval, the velocity between samples exceeds the limit (3 deg/s) a little.
    assert 1e-6 < e.max_violation[0] < 1e-2 * 3.0
    assert ours.max_violation <= 1e-7 and abs(e.objective[0] - ours.objective) <= 1e-3 * ours.objective


def test_the_derivatives_match_finite_differences():
    """The hand-written gradient, Jacobian and Hessian of the NLP against central differences."""
    p = TimeJerkProblem.from_environment(problems.task("random_6x10"), k_t=0.5)
    nlp = largescale.Nlp(p, 1e-9)
    rng = np.random.default_rng(3)
    x = nlp.x0(p.uniform_start() * rng.uniform(0.7, 1.3, p.intervals)) * rng.uniform(0.9, 1.1, nlp.nx)
    lam = rng.normal(size=nlp.ng)
    eps = 1e-6
    E = np.eye(nlp.nx) * eps
    grad = np.array([(nlp.objective(x + e) - nlp.objective(x - e)) / (2 * eps) for e in E])
    assert np.allclose(nlp.gradient(x), grad, rtol=1e-5, atol=1e-6)
    jac = np.array([(nlp.constraints(x + e) - nlp.constraints(x - e)) / (2 * eps) for e in E]).T

    def jacobian(y):                                  # the CSC nonzeros as the dense matrix
        return sparse.csc_matrix((nlp.jacobian(y), nlp.jac_row, nlp.jac_colind), shape=(nlp.ng, nlp.nx)).toarray()

    assert np.allclose(jacobian(x), jac, rtol=1e-5, atol=1e-6)

    def lagrangian_gradient(y):
        return 2.0 * nlp.gradient(y) + jacobian(y).T @ lam

    hess = np.array([(lagrangian_gradient(x + e) - lagrangian_gradient(x - e)) / (2 * eps) for e in E])
    H = sparse.csc_matrix((nlp.hessian(x, 2.0, lam), nlp.hess_row, nlp.hess_colind), shape=(nlp.nx, nlp.nx)).toarray()
    assert np.all(nlp.hess_row <= np.repeat(np.arange(nlp.nx), np.diff(nlp.hess_colind)))   # upper triangle
    H = H + np.triu(H, 1).T
    assert np.allclose(H, hess, rtol=1e-4, atol=1e-5)


def test_a_failed_first_start_tries_the_next_and_keeps_the_best():
    p = TimeJerkProblem.from_environment(problems.task("circle_25"), k_t=1.0)
    a = largescale.run(p, max_iter=3)
    assert a.starts == 2 and a.status == "Maximum_Iterations_Exceeded" and a.iterations == 6
    b = largescale.run(p)
    assert b.starts == 1 and b.status in ipopt.SUCCESS


def test_a_dense_answer_sampled_densely_stays_within_every_limit():
    """circle_385 at K_T = 1 (velocity peaks inside intervals on their limit): 64 samples per interval of
    the answer's spline, against the limits themselves, not against the exact check that judged it."""
    p = TimeJerkProblem.from_environment(problems.task("circle_385"), k_t=1.0)
    a = largescale.run(p)
    traj = p.trajectory(a.h)
    s = np.linspace(0.0, 1.0, 64, endpoint=False)
    t = (traj.knot_times[:-1, None] + a.h[:, None] * s).ravel()
    lim = p.limits
    peaks = {order: np.abs(traj(t, order)).max(axis=0) / np.asarray(limit, float)
             for order, limit in ((1, lim.velocity_deg_s), (2, lim.acceleration_deg_s2), (3, lim.jerk_deg_s3))}
    assert all(peak.max() <= 1.0 + 1e-9 for peak in peaks.values()), peaks
    assert peaks[1].max() > 0.999                                     # the velocity limit binds
    assert a.h.sum() <= lim.total_time_s
    assert np.allclose(traj(traj.knot_times[[0, *range(2, p.intervals - 1), p.intervals]], 0).T,
                       p.waypoints, atol=1e-9)


def test_a_failed_large_scale_solve_on_a_long_task_says_why_instead_of_minutes_of_slsqp(monkeypatch):
    """circle_385 with large_max_iter = 1 fell back on dense multi-start SLSQP and ran past 590 s: above
    DENSE_FALLBACK_MAX intervals the answer comes back at once with IPOPT's reason."""
    from alcpso.solvers import recommended

    def no_dense(*args, **kwargs):
        raise AssertionError("dense SLSQP was run")

    monkeypatch.setattr(recommended, "run_starts", no_dense)
    env = problems.task("circle_385")
    env = env.with_changes(recommended=replace(env.recommended, large_max_iter=1))
    p = TimeJerkProblem.from_environment(env, k_t=1.0)
    assert p.intervals > recommended.DENSE_FALLBACK_MAX
    r = solve(p, "recommended", env, seed=1)
    assert "Maximum_Iterations_Exceeded after" in r.message and "dense SLSQP is not tried above" in r.message
    assert r.max_violation > 1e-7 and "large_max_iter" in r.message


def test_a_kept_solver_gives_what_a_new_one_gives(paper_problem, monkeypatch):
    """IPOPT's built solver is kept for the next NLP of the same structure (ipopt.solver): a sweep of K_T
    through one kept solver gives every answer bit for bit as a fresh build does, and its progress
    lines go to the caller of the moment."""
    from dataclasses import replace

    ipopt._kept.clear()
    built, new = [], ipopt.Solver.__init__

    def counted(self, *args, **kwargs):
        built.append(1)
        new(self, *args, **kwargs)

    monkeypatch.setattr(ipopt.Solver, "__init__", counted)
    kept = [largescale.run(replace(paper_problem, k_t=k)) for k in (1.0, 0.5, 0.0, 1.0)]
    assert len(built) == 1 and len(ipopt._kept) == 1
    for k, a in zip((1.0, 0.5, 0.0, 1.0), kept):
        ipopt._kept.clear()
        fresh = largescale.run(replace(paper_problem, k_t=k))
        assert a.h.tolist() == fresh.h.tolist() and a.iterations == fresh.iterations
    lines = []
    monkeypatch.setattr(largescale, "PROGRESS_S", 0.0)
    largescale.run(paper_problem, say=lines.append)
    assert lines and all(line.startswith("large-scale: iteration") for line in lines)
    assert all(s.nlp is None and s.iteration is None for s in ipopt._kept.values())   # nothing held
