"""alcpso.peers and alcpso.report.suite: the peers keep to their budgets and their seeds, a trace says
what the problem saw, and the suite's measures count what they say on hand-made data."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from alcpso import load, peers, study
from alcpso.report import suite
from alcpso.task.problem import TimeJerkProblem

ENV = load()
PROBLEM = TimeJerkProblem.from_environment(ENV, k_t=1.0)


def test_traced_records_each_improvement_of_the_best_feasible_f():
    traced = peers.Traced(PROBLEM)
    rng = np.random.default_rng(3)
    batches = [PROBLEM.uniform_start()[None, :] * s for s in (1.0, 0.5, 0.9)] + [rng.uniform(1, 12, (7, 8))]
    best, expected, seen = math.inf, [], 0
    for H in batches:
        e = traced.evaluate(H)
        seen += len(H)
        ok = e.max_violation <= 1e-4
        if ok.any() and e.objective[ok].min() < best:
            best = float(e.objective[ok].min())
            expected.append((seen, best))
    assert traced.nfev == seen == 10
    assert [(n, f) for n, _, f in traced.trace] == expected and len(expected) >= 2
    assert all(t >= 0 for _, t, _ in traced.trace) and traced.intervals == PROBLEM.intervals


def test_a_solver_on_a_traced_problem_gives_the_same_answer():
    from alcpso.solvers import solve

    for method in ("alcpso", "sqp"):
        plain = solve(TimeJerkProblem.from_environment(ENV, k_t=0.5), method, ENV, seed=5)
        traced = peers.Traced(TimeJerkProblem.from_environment(ENV, k_t=0.5))
        r = solve(traced, method, ENV, seed=5)
        np.testing.assert_array_equal(r.h, plain.h)
        assert traced.nfev >= r.nfev and traced.best <= r.objective + 1e-12


@pytest.mark.parametrize("peer", peers.PEERS)
def test_each_peer_keeps_its_budget_and_its_seed(peer):
    if peer not in peers.available():            # not importorskip: importing pyswarms first makes it log to a file
        pytest.skip(f"{peer} is not installed (the peers extra)")
    job = study.Job("paper", peer, 1.0, 100.0, 11)
    a, b = peers.run(ENV, job, per_interval=100), peers.run(ENV, job, per_interval=100)
    assert a["error"] == "" and a["h"] == b["h"] and a["trace"].count(",") == b["trace"].count(",")
    # 100 per interval, 8 intervals, a generation short at most
    assert a["nfev"] <= 800 and a["nfev"] >= 800 - 40
    e = PROBLEM.evaluate(np.array([json.loads(a["h"])]))
    assert (a["objective"], a["max_violation"]) == (e.objective[0], e.max_violation[0])
    trace = np.array(json.loads(a["trace"]))
    assert trace[-1, 0] == a["nfev"] and np.all(np.diff(trace[:, 2]) <= 0)
    if a["feasible"]:                                          # the answer is one of the points it evaluated
        assert trace[-1, 2] <= a["objective"]
    assert peers.run(ENV, study.Job("paper", peer, 1.0, 100.0, 12), per_interval=100)["h"] != a["h"]


def test_an_unknown_method_is_an_error_row():
    row = peers.run(ENV, study.Job("paper", "nope", 1.0, 100.0, 1))
    assert row["error"].startswith("InputError: unknown method 'nope'") and row["trace"] == "[]"


def frame(rows):
    return pd.DataFrame(rows, columns=["problem", "method", "k_t", "seed", "objective", "feasible", "trace"])


def test_hits_success_and_profiles_on_hand_made_runs():
    runs = frame([
        ("a", "x", 1.0, 1, 100.0, True, "[[10, 1.0, 120.0], [50, 2.0, 100.05], [90, 4.0, 100.0]]"),
        ("a", "y", 1.0, 1, 100.5, True, "[[20, 0.5, 100.5]]"),
        ("a", "z", 1.0, 1, 90.0, False, "[]"),                  # lower f but infeasible: never a hit
        ("b", "x", 1.0, 1, 10.0, True, "[[5, 0.1, 10.0]]"),
        ("b", "y", 1.0, 1, 10.0, True, "[[40, 0.2, 10.0]]"),
        ("b", "z", 1.0, 1, 10.0, True, "[[80, 0.05, 10.0]]"),
    ])
    best = suite.best_known_frame(runs, reference="/nonexistent")
    assert best.loc[("a", 1.0), "f"] == 100.0 and best.loc[("a", 1.0), "source"] == "this benchmark (x)"
    h = suite.hits(runs, best, [1e-2, 1e-3, 1e-4])
    x = h[(h["problem"] == "a") & (h["method"] == "x")].set_index("precision")
    assert list(x["nfev"]) == [50, 50, 90] and list(x["seconds"]) == [2.0, 2.0, 4.0]
    y = h[(h["problem"] == "a") & (h["method"] == "y")].set_index("precision")
    assert list(y["nfev"]) == [20, math.inf, math.inf]
    assert np.isinf(h.loc[h["method"] == "z", "nfev"].iloc[:3]).all()
    s = suite.success(runs, best, 1e-3)
    assert s.at["x", "all"] == 1.0 and s.at["y", "a"] == 0.0 and s.at["y", "b"] == 1.0 and s.at["z", "all"] == 0.5
    by = suite.success_by_precision(runs, best)
    assert by.at["y", "within 1 %"] == 1.0 and by.at["y", "within 0.1 %"] == 0.5
    ratio = suite.profile(h, "nfev", 1e-3)
    assert ratio.loc[("a", 1.0, 1)].tolist() == [1.0, math.inf, math.inf]
    assert ratio.loc[("b", 1.0, 1)].tolist() == [1.0, 8.0, 16.0]
    sec = suite.profile(h, "seconds", 1e-3)
    assert sec.loc[("b", 1.0, 1)].tolist() == [2.0, 4.0, 1.0]
    a = suite.best_known_frame(runs.assign(objective=runs["objective"]), reference=None)
    assert len(a) == 2
    suite.ecdf_figure(h), suite.profile_figure(h)


def test_best_known_takes_a_lower_reference(tmp_path):
    runs = frame([("a", "x", 1.0, 1, 100.0, True, "[]")])
    (tmp_path / "best.csv").write_text("# made by hand\ntask,k_t,objective\na,1.0,99.0\nb,1.0,5.0\n")
    best = suite.best_known_frame(runs, reference=tmp_path / "best.csv")
    assert best.loc[("a", 1.0), "f"] == 99.0 and best.loc[("a", 1.0), "source"] == "data/problems/best_known.csv"
    assert ("b", 1.0) not in best.index                          # only the pairs that were run


def test_sizes_and_tasks():
    assert set(suite.SIZES) == {"tiny", "quick", "full"}
    with pytest.raises(Exception, match="size must be one of"):
        suite.size("huge")
    envs = suite.tasks(["paper"], {"sqp": {"starts": 2}})
    assert envs["paper"].sqp.starts == 2
    with pytest.raises(Exception, match="no suite task 'nope'"):
        suite.tasks(["nope"])
