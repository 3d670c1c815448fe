"""alpha = "auto": K_T means the same on every task, in any units (``problem.balanced_alpha``)."""

from dataclasses import replace

import numpy as np
import pytest

from alcpso.base import resources
from alcpso.base.errors import InputError
from alcpso.solvers import solve
from alcpso.task import environment, problems
from alcpso.task.problem import TimeJerkProblem, alpha_of, balanced_alpha


@pytest.mark.parametrize("name", ["zhao2022_6x6", "yu2025_6x4", "ur5_polyline"])
def test_a_sweep_of_k_t_moves_from_least_time_to_least_jerk(name):
    """Four weightings, four trajectories: total time up, jerk integral down, strictly, each feasible."""
    env = problems.task(name)
    assert env.objective.alpha is None
    runs = [solve(TimeJerkProblem.from_environment(env, k_t=k), "recommended", env, seed=1) for k in (1, 0.5, 0.2, 0)]
    T, J = np.array([r.total_time for r in runs]), np.array([r.jerk_integral for r in runs])
    assert all(r.max_violation <= 1e-7 for r in runs)
    assert np.all(np.diff(T) > 1e-3 * T[0]) and np.all(np.diff(J) < 0), (T, J)
    assert T[-1] == pytest.approx(env.limits.total_time_s, rel=1e-6)
    assert 1.15 < T[1] / T[0] < 2.0                     # K_T = 0.5 trades, near 1.3 times the least time


def test_the_balance_does_not_depend_on_the_units():
    """The same task in degrees and in another unit (every angle times 1/57.3, as radians): the same h."""
    p = TimeJerkProblem.from_environment(problems.task("zhao2022_6x6"), k_t=0.5)
    s = 1 / 57.29577951308232
    lim = p.limits
    scaled = replace(lim, velocity_deg_s=tuple(s * v for v in lim.velocity_deg_s),
                     acceleration_deg_s2=tuple(s * v for v in lim.acceleration_deg_s2),
                     jerk_deg_s3=tuple(s * v for v in lim.jerk_deg_s3))
    q = TimeJerkProblem(p.waypoints * s, scaled, balanced_alpha(p.waypoints * s, scaled), 0.5)
    assert q.alpha == pytest.approx(p.alpha / s ** 2, rel=1e-9)
    a, b = solve(p, "sqp", None, seed=1), solve(q, "sqp", None, seed=1)
    assert np.allclose(a.h, b.h, rtol=1e-6) and a.objective == pytest.approx(b.objective, rel=1e-9)


def test_auto_is_the_default_and_the_papers_file_keeps_100(tmp_path):
    assert environment.load().objective.alpha == 100.0
    assert alpha_of(environment.load()) == 100.0
    text = resources.data("problems", "zhao2022_6x6.toml").read_text()
    f = tmp_path / "t.toml"
    f.write_text("\n".join(x for x in text.splitlines() if not x.startswith("alpha")) + "\n")
    env = environment.load(f)
    assert env.objective.alpha is None and alpha_of(env) == alpha_of(problems.task("zhao2022_6x6"))
    f.write_text(text.replace('alpha = "auto"', 'alpha = "automatic"'))
    with pytest.raises(InputError, match=r"\[objective\] alpha must be a number"):
        environment.load(f)
