"""alcpso.pareto: the front's shape, its two ends against the single-objective optima, a small task's front
against a dense grid, NSGA-II and the indicators, and `alcpso pareto` with bad input.

The dense grid is independent of every solver: a 2-joint task with 3 intervals, directions w on the simplex
Σw = 1 on a fine grid, and time scaling (c w gives q(t / c): velocity, acceleration, jerk scale as c^-1,
c^-2, c^-3 and the jerk integral as c^-5), so that every direction's least feasible time and its jerk at
any τ are closed forms. The grid's front at τ is min over directions feasible at τ of J(w) τ^-5.
"""

from __future__ import annotations

import builtins
import json

import numpy as np
import pandas as pd
import pytest

from alcpso import TimeJerkProblem, cli, load, pareto
from alcpso.base.errors import InputError
from alcpso.solvers import solve
from alcpso.solvers.space import scale_range
from alcpso.task import environment

SMALL = {"waypoints": {"joints_deg": [[0.0, 40.0], [10.0, -20.0]]},
         "limits": {"velocity_deg_s": [4.0, 3.0], "acceleration_deg_s2": [2.0, 2.5], "jerk_deg_s3": [3.0, 2.0],
                    "total_time_s": 20.0},
         "objective": {"alpha": 100.0, "k_t": [1.0, 0.0]}}


def small_env(**limits):
    raw = {**SMALL, "limits": {**SMALL["limits"], **limits}}
    return environment.from_dict(raw, source="small task")


@pytest.fixture(scope="module")
def small_front():
    return pareto.front(small_env(), points=9, map=builtins.map, progress=lambda line: None)


@pytest.fixture(scope="module")
def paper_front():
    return pareto.front(load(), points=4, map=builtins.map, progress=lambda line: None)


def directions(step: int, centre=None, radius: float = 0.0):
    """Directions w with Σw = 1, w > 0: the whole simplex at spacing 1/step, or a square of half-width
    ``radius`` around ``centre`` (in the first two coordinates) on a step x step grid."""
    if centre is None:
        a = np.arange(1, step) / step
        u, v = np.meshgrid(a, a, indexing="ij")
    else:
        a = np.linspace(-radius, radius, step)
        u, v = np.meshgrid(a + centre[0], a + centre[1], indexing="ij")
    W = np.column_stack([u.ravel(), v.ravel(), 1.0 - u.ravel() - v.ravel()])
    return W[(W > 1e-9).all(axis=1)]          # 1 - u - v of 1e-16 is the simplex's edge, rounded


class DenseGrid:
    """The front of a 3-interval task by exhaustive search over directions (no solver involved)."""

    def __init__(self, env, step: int = 600):
        self.p = TimeJerkProblem.from_environment(env, k_t=0.0)
        self.step = step
        self.W = directions(step)
        self.s_min, self.j_unit = self.scaled(self.W)

    def scaled(self, W):
        s_min, _ = scale_range(self.p, W)            # each row has Σw = 1, so s_min is its least time
        return s_min, self.p.evaluate(W).jerk_integral

    def t_min(self) -> float:
        w = self.W[np.argmin(self.s_min)]
        return float(self.scaled(directions(201, w, 2.0 / self.step))[0].min())

    def __call__(self, tau: float) -> float:
        """min J over h with Σh = τ within the limits: the best coarse direction, refined around it."""
        ok = self.s_min <= tau
        w = self.W[ok][np.argmin(self.j_unit[ok])] if ok.any() else self.W[np.argmin(self.s_min)]
        s_min, j_unit = self.scaled(directions(201, w, 2.0 / self.step))
        j = np.concatenate([j_unit[s_min <= tau], self.j_unit[ok]])
        return float(j.min() * tau ** -5.0)


# ---------------------------------------------------------------------------------------------
# the front


def test_front_is_nondominated_sorted_and_jerk_falls(small_front, tmp_path):
    path = pareto.write_front(small_front, tmp_path / "front.csv")
    raw = pd.read_csv(path)
    assert list(raw.columns) == list(pareto.COLUMNS)
    df = pareto.read_front(path)
    assert set(df["scheme"]) <= {"weighted", "epsilon"} and df["feasible"].all()
    assert (df["max_violation"] <= 1e-4).all()
    t, j = df["total_time"].to_numpy(), df["jerk_integral"].to_numpy()
    assert np.all(np.diff(t) > 0) and np.all(np.diff(j) < 0)
    # no point of all that were computed dominates a front point
    ok = small_front[small_front["feasible"]]
    for r in df.itertuples():
        better = (ok["total_time"] <= r.total_time) & (ok["jerk_integral"] < r.jerk_integral * (1 - 1e-6))
        assert not (better & (ok["total_time"] < r.total_time * (1 - 1e-6))).any()
    # each row's numbers follow from its own h, at its own K_T and time limit
    for r in df.itertuples():
        p = pareto.limited(TimeJerkProblem.from_environment(small_env(), k_t=0.0), r.tau, r.k_t)
        e = p.evaluate(np.array([r.h]))
        assert (e.total_time[0], e.jerk_integral[0], e.objective[0]) == (r.total_time, r.jerk_integral, r.objective)
        assert r.total_time <= r.tau * (1 + 1e-6)


def test_front_matches_a_dense_grid(small_front):
    """Every epsilon and weighted point lies on the grid's front to 0.05 %, and the minimum times agree."""
    grid = DenseGrid(small_env())
    t_star = grid.t_min()
    eps = small_front[small_front["scheme"] == "epsilon"]
    assert eps["total_time"].min() == pytest.approx(t_star, rel=1e-5)
    for r in eps.itertuples():
        ref = grid(max(r.tau, t_star))
        if r.tau > t_star * (1 + 1e-4):                # at the minimum time itself J is ill-conditioned
            assert r.jerk_integral <= ref * (1 + 1e-5), r.tau    # never worse than the grid
        assert r.jerk_integral == pytest.approx(ref, rel=5e-4), r.tau
    for r in small_front[small_front["scheme"] == "weighted"].itertuples():
        assert r.jerk_integral == pytest.approx(grid(max(r.total_time, t_star)), rel=5e-4), r.k_t
    # the front bends: near the minimum time the scaled K_T = 0 optimum is no longer within the limits
    p = TimeJerkProblem.from_environment(small_env(), k_t=0.0)
    assert (eps["tau"] < pareto.scaled_range(p, np.array(eps.iloc[-1]["h"]))).sum() >= 4


def test_time_scaling_law():
    """c h gives q(t / c): velocity, acceleration and jerk scale as c^-1, c^-2, c^-3, the jerk integral as c^-5."""
    p = TimeJerkProblem.from_environment(load(), k_t=0.0)
    h = np.random.default_rng(3).uniform(2.0, 9.0, p.intervals)
    e1, e2 = p.evaluate(h[None, :]), p.evaluate(1.7 * h[None, :])
    N = p.joints
    lim = np.concatenate([p.limits.velocity_deg_s, p.limits.acceleration_deg_s2, p.limits.jerk_deg_s3])
    m1, m2 = e1.g[0, :3 * N] + lim, e2.g[0, :3 * N] + lim
    np.testing.assert_allclose(m2, m1 * np.repeat(1.7 ** -np.arange(1.0, 4.0), N), rtol=1e-10)
    assert e2.jerk_integral[0] == pytest.approx(e1.jerk_integral[0] * 1.7 ** -5, rel=1e-10)


def test_epsilon_at_tm_is_the_kt0_optimum_and_at_tmin_the_kt1_time(paper_front):
    env = load()
    eps = paper_front[paper_front["scheme"] == "epsilon"].sort_values("tau")
    kt0 = solve(TimeJerkProblem.from_environment(env, k_t=0.0), "multistart", env.with_changes(
        sqp=env.sqp.__class__(**{**env.sqp.__dict__, "starts": 12})), seed=1)
    last = eps.iloc[-1]
    assert last["tau"] == env.limits.total_time_s
    assert last["jerk_integral"] == pytest.approx(kt0.jerk_integral, rel=1e-7)
    np.testing.assert_allclose(last["h"], kt0.h, rtol=1e-4)
    kt1 = solve(TimeJerkProblem.from_environment(env, k_t=1.0), "multistart", env.with_changes(
        sqp=env.sqp.__class__(**{**env.sqp.__dict__, "starts": 12})), seed=1)
    first = eps.iloc[0]
    assert first["total_time"] == pytest.approx(kt1.total_time, rel=1e-7)
    assert first["tau"] == pytest.approx(kt1.total_time, rel=1e-7)
    w = paper_front[paper_front["scheme"] == "weighted"]
    assert w[w["k_t"] == 1.0]["total_time"].iloc[0] == pytest.approx(kt1.total_time, rel=1e-7)
    assert w[w["k_t"] == 0.0]["objective"].iloc[0] == pytest.approx(kt0.objective, rel=1e-7)


def test_front_points_within_limits_by_dense_sampling(paper_front):
    """Sampled at 200 Hz, no front point exceeds a limit by more than 1e-4 (the evaluator is not asked)."""
    env = load()
    p = TimeJerkProblem.from_environment(env, k_t=0.0)
    lim = env.limits
    for r in pareto.nondominated(paper_front).itertuples():
        _, s = p.trajectory(np.array(r.h)).sample(200.0)
        assert (np.abs(s["velocity"]).max(axis=0) <= np.array(lim.velocity_deg_s) + 1e-4).all()
        assert (np.abs(s["acceleration"]).max(axis=0) <= np.array(lim.acceleration_deg_s2) + 1e-4).all()
        assert (np.abs(s["jerk"]).max(axis=0) <= np.array(lim.jerk_deg_s3) + 1e-4).all()
        assert sum(r.h) <= r.tau + 1e-4


def test_any_map_gives_the_same_front(small_front):
    """Calls are independent and pure: run in reverse order by another map, the frame is the same."""
    def reversed_map(fn, *iterables):
        args = list(zip(*iterables))
        return list(reversed([fn(*a) for a in reversed(args)]))

    other = pareto.front(small_env(), points=9, map=reversed_map, progress=lambda line: None)
    cols = [c for c in other.columns if c != "wall_s"]
    pd.testing.assert_frame_equal(other[cols], small_front[cols])


def test_another_method_solves_each_point(small_front):
    """--method alcpso: every point by ALCPSO (a small budget here). Its ends agree with SLSQP's; at the
    minimum time itself, where the feasible set is a point, it finds nothing feasible and the point is
    left off the front."""
    raw = {**SMALL, "alcpso": {"k_max": 40, "nu_max": 8}}
    env = environment.from_dict(raw, source="small task")
    df = pareto.front(env, points=3, method="alcpso", map=builtins.map, progress=lambda line: None)
    assert (df["method"] == "alcpso").all()
    eps, ref = df[df["scheme"] == "epsilon"], small_front[small_front["scheme"] == "epsilon"]
    assert eps["feasible"].tolist() == [False, True, True]
    assert eps["jerk_integral"].iloc[-1] == pytest.approx(ref["jerk_integral"].iloc[-1], rel=1e-2)
    w = df[df["scheme"] == "weighted"]
    assert w["feasible"].all()
    assert w["total_time"].iloc[-1] == pytest.approx(small_front.attrs["t_min"], rel=1e-2)
    assert len(pareto.nondominated(df)) == int(df["feasible"].sum()) - 1     # K_T = 0 and τ = T_m: one point


def test_nondominated_filter_against_brute_force():
    rng = np.random.default_rng(0)
    T, J = rng.random(300), rng.random(300)
    T[10], J[10] = T[11], J[11]                      # an exact duplicate: kept once
    keep = pareto.nondominated_mask(T, J)
    brute = np.array([not np.any((T <= T[i]) & (J <= J[i]) & ((T < T[i]) | (J < J[i]))) for i in range(300)])
    brute[10] = False
    assert np.array_equal(keep, brute)


def test_tau_grid_spans_the_minimum_time_to_tm(small_front):
    eps = small_front[small_front["scheme"] == "epsilon"]["tau"].to_numpy()
    assert eps[0] == small_front.attrs["t_min"] and eps[-1] == 20.0 and np.all(np.diff(eps) > 0)


@pytest.mark.parametrize("points", [2, 3, 7, 8, 9, 41, 161])
def test_epsilon_rounds_solve_every_point_once(points):
    rounds = pareto.epsilon_rounds(points)
    assert sum(rounds) == points and rounds[0] >= 2 and all(r >= 1 for r in rounds)
    assert len(rounds) == 1 if points < pareto.REFINE_FROM else len(rounds) > 1


def test_refinement_goes_where_the_front_is_coarsest():
    """A front known at 5 points, with one step ten times as deep as the others: the new time limits
    go into it first, and are spread evenly in time inside each step."""
    T = np.array([10.0, 11.0, 12.0, 13.0, 14.0])
    J = 10.0 ** np.array([4.0, 1.3, 1.2, 1.1, 1.0])
    records = [{"feasible": True, "total_time": t, "jerk_integral": j} for t, j in zip(T, J)]
    taus = pareto.refine_taus(records, 3, 10.0, 14.0)
    np.testing.assert_allclose(taus, [10.25, 10.5, 10.75])
    more = pareto.refine_taus(records, 12, 10.0, 14.0)
    assert len(more) == 12 and ((more > 10.0) & (more < 11.0)).sum() > 3
    assert np.all((more > 10.0) & (more < 14.0))


def test_refined_front_covers_more_than_one_round_of_the_same_size():
    pytest.importorskip("pymoo")
    env = small_env()
    a = pareto.anchors(env, builtins.map)
    one = pareto.front(env, 7, map=builtins.map, schemes=["epsilon"], progress=lambda line: None, anchor_records=a)
    refined = pareto.front(env, 8, map=builtins.map, schemes=["epsilon"], progress=lambda line: None,
                           anchor_records=a)
    assert len(refined) == 8 and refined["feasible"].all()
    fronts = {name: (pareto.nondominated(df)["total_time"].to_numpy(),
                     pareto.nondominated(df)["jerk_integral"].to_numpy())
              for name, df in (("one", one), ("refined", refined))}
    q = pareto.quality(fronts, pareto.best_known_front(*fronts.values()))
    assert q.at["refined", "hypervolume"] > q.at["one", "hypervolume"]


def test_best_subset_hypervolume_is_the_best_choice_of_k_points():
    pytest.importorskip("pymoo")
    import itertools

    from pymoo.indicators.hv import HV

    rng = np.random.default_rng(3)
    F = np.column_stack([np.sort(rng.random(10)), np.sort(rng.random(10))[::-1]])
    hv = HV(ref_point=np.array(pareto.REFERENCE))
    for k in (1, 2, 4, 10):
        brute = max(hv(F[list(c)]) for c in itertools.combinations(range(10), k))
        assert pareto.best_subset_hypervolume(F, k) == pytest.approx(brute, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# NSGA-II and the indicators


def test_hypervolume_and_igd_of_known_sets():
    pytest.importorskip("pymoo")
    best = (np.array([10.0, 20.0]), np.array([100.0, 1.0]))        # (0, 1) and (1, 0) in indicator space
    q = pareto.quality({"best": best, "one": (np.array([20.0]), np.array([1.0]))}, best)
    # two corners with reference (1.1, 1.1): 1.1 * 0.1 + 0.1 * 1.1 - 0.1 * 0.1 = 0.21; one corner: 1.1 * 0.1
    assert q.at["best", "hypervolume"] == pytest.approx(0.21)
    assert q.at["best", "hv % of best-known"] == pytest.approx(100.0) and q.at["best", "IGD"] == 0.0
    assert q.at["one", "hypervolume"] == pytest.approx(0.11)
    assert q.at["one", "IGD"] == pytest.approx(np.sqrt(2) / 2)


def test_nsga2_is_seeded_feasible_and_on_or_above_the_grid_front():
    pytest.importorskip("pymoo")
    env = small_env()
    a = pareto.nsga2(env, 2000, seed=5, pop_size=40)
    b = pareto.nsga2(env, 2000, seed=5, pop_size=40)
    assert a["nfev"] == 2000 and len(a["total_time"]) > 0
    assert a["total_time"] == b["total_time"] and a["h"] == b["h"]
    p = TimeJerkProblem.from_environment(env, k_t=0.0)
    assert (p.evaluate(np.array(a["h"])).max_violation <= 1e-4).all()
    grid = DenseGrid(env)
    for t, j in zip(a["total_time"], a["jerk_integral"]):
        assert j >= grid(t) * (1 - 1e-3)             # nothing beats the true front


# ---------------------------------------------------------------------------------------------
# bad input and the command line


def test_an_energy_weight_is_left_out_of_the_front_and_said():
    """With [objective] k_e = 1 the points minimised alpha J + k_e E and were labelled the time-jerk
    front: the front is the time-jerk one whatever k_e, and its progress says k_e was left out."""
    plain = environment.load("data/problems/ur5_torque.toml")
    heavy = environment.load("data/problems/ur5_torque.toml", overrides={"objective": {"k_e": 1.0}})
    ends = pareto.anchors(plain, starts=0)
    lines = []
    ours = pareto.front(heavy, points=2, map=builtins.map, schemes=["epsilon"], progress=lines.append,
                        anchor_records=ends)
    theirs = pareto.front(plain, points=2, map=builtins.map, schemes=["epsilon"], progress=lambda line: None,
                          anchor_records=ends)
    assert "k_e = 1 is left out" in lines[0]
    pd.testing.assert_frame_equal(ours[list(pareto.COLUMNS)], theirs[list(pareto.COLUMNS)])
    assert pareto.anchors(heavy, starts=0)[1]["jerk_integral"] == ends[1]["jerk_integral"]


def test_minimum_time_beyond_tm_is_an_empty_front():
    with pytest.raises(InputError, match="minimum time .* exceeds .* the front is empty"):
        pareto.front(small_env(total_time_s=10.0), points=3, map=builtins.map, progress=lambda line: None)


@pytest.mark.parametrize("points", [1, 0, -3])
def test_too_few_points(points):
    with pytest.raises(InputError, match="points must be a whole number >= 2"):
        pareto.front(small_env(), points=points, map=builtins.map)


def test_unknown_method():
    with pytest.raises(InputError, match="method 'nope' is not a solver"):
        pareto.front(small_env(), points=3, method="nope", map=builtins.map)


def write_env(tmp_path, **limits):
    lim = {**SMALL["limits"], **limits}
    text = (f"[waypoints]\njoints_deg = {SMALL['waypoints']['joints_deg']}\n[limits]\n"
            + "".join(f"{k} = {v}\n" for k, v in lim.items())
            + "[objective]\nalpha = 100.0\nk_t = [1.0, 0.0]\n")
    path = tmp_path / "small.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("argv, needle", [
    (["--points", "1"], "--points must be a whole number >= 2"),
    (["--points", "x"], "--points"),
    (["--method", "nope"], "--method 'nope' is not a solver"),
    (["--workers", "0"], "--workers"),
])
def test_cli_bad_input_is_one_line_exit_2(tmp_path, capsys, argv, needle):
    code = cli.main(["pareto", "--env", str(write_env(tmp_path)), "--out", str(tmp_path / "o"), *argv])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and needle in err
    assert not (tmp_path / "o").exists()


def test_cli_empty_front_is_one_line_exit_2(tmp_path, capsys):
    code = cli.main(["pareto", "--env", str(write_env(tmp_path, total_time_s=10.0)), "--points", "3",
                     "--workers", "1", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and "the front is empty" in err[-1]                 # found by the anchors' solves,
    assert [line for line in err if "error" in line] == err[-1:]       # after their progress lines
    assert not (tmp_path / "o" / "front.csv").exists()


def test_cli_writes_the_front(tmp_path, capsys, small_front):
    code = cli.main(["pareto", "--env", str(write_env(tmp_path)), "--points", "9", "--workers", "1",
                     "--out", str(tmp_path / "o"), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["points"] == len(pareto.nondominated(small_front))
    df = pareto.read_front(tmp_path / "o" / "front.csv")
    ref = pareto.nondominated(small_front)
    np.testing.assert_array_equal(df["jerk_integral"], ref["jerk_integral"])
    assert [list(h) for h in df["h"]] == [list(h) for h in ref["h"]]
