"""The IK's integrator, ``alcpso.task.ode.dop853``, against scipy's ``solve_ivp(method="DOP853",
dense_output=True)``: every step, every right-hand side call, every interpolated value and every
verdict the same, bit for bit; and an IK task solved without importing scipy.integrate."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from alcpso.task.accuracy import _nearest
from alcpso.task.ode import TOO_SMALL_STEP, dop853


def van_der_pol(t, y):
    return [y[1], 5.0 * (1 - y[0] ** 2) * y[1] - y[0]]


def lorenz(t, y):
    return [10 * (y[1] - y[0]), y[0] * (28 - y[2]) - y[1], y[0] * y[1] - 8 / 3 * y[2]]


def kepler(t, y):                    # a 4-state orbit of eccentricity 0.9: steps from 1e-4 to 1
    r3 = (y[0] ** 2 + y[1] ** 2) ** 1.5
    return [y[2], y[3], -y[0] / r3, -y[1] / r3]


@pytest.mark.parametrize("fun, y0, span", [(van_der_pol, [2.0, 0.0], (0.3, 20.0)),
                                           (lorenz, [1.0, 1.0, 1.0], (0.0, 5.0)),
                                           (kepler, [0.1, 0.0, 0.0, np.sqrt(19.0)], (0.0, 8.0))])
@pytest.mark.parametrize("rtol, atol", [(1e-10, 1e-12), (1e-6, 1e-9), (1e-3, 1e-6)])
def test_every_step_and_value_is_solve_ivps(fun, y0, span, rtol, atol):
    ref = solve_ivp(fun, span, y0, method="DOP853", rtol=rtol, atol=atol, dense_output=True)
    ours = dop853(fun, *span, y0, rtol, atol)
    assert ref.success and ours.success and ours.message == ref.message and ours.nfev == ref.nfev
    assert np.array_equal(ours.t, ref.t) and np.array_equal(ours.y, ref.y)
    t = np.random.default_rng(0).uniform(*span, 2000)             # unsorted, as the IK's reads are
    t[:3] = span[0], span[1], ref.t[len(ref.t) // 2]               # the ends and a step boundary
    assert np.array_equal(ours.sol(t), ref.sol(t))
    assert np.array_equal(ours.sol(t[5]), ref.sol(t[5]))


def test_a_step_too_small_and_an_empty_span_end_as_solve_ivps():
    def blow_up(t, y):
        return [y[0] ** 2]

    ref = solve_ivp(blow_up, (0.0, 2.0), [1.0], method="DOP853", rtol=1e-10, atol=1e-12, dense_output=True)
    ours = dop853(blow_up, 0.0, 2.0, [1.0], 1e-10, 1e-12)
    assert not ref.success and not ours.success and ours.message == ref.message == TOO_SMALL_STEP
    assert np.array_equal(ours.t, ref.t) and np.array_equal(ours.y, ref.y)
    ref = solve_ivp(lorenz, (1.0, 1.0), [1.0, 2.0, 3.0], method="DOP853", dense_output=True)
    ours = dop853(lorenz, 1.0, 1.0, [1.0, 2.0, 3.0], 1e-3, 1e-6)
    assert np.array_equal(ours.t, ref.t) and np.array_equal(ours.y, ref.y)
    assert np.array_equal(ours.sol(np.array([1.0, 1.0])), ref.sol(np.array([1.0, 1.0])))


def test_the_nearest_vertex_is_the_k_d_trees():
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(1)
    for _ in range(50):
        points, vertices = rng.normal(size=(rng.integers(1, 300), 3)), rng.normal(size=(rng.integers(2, 300), 3))
        d, j = _nearest(points, vertices)
        ref_d, ref_j = cKDTree(vertices).query(points)
        assert np.array_equal(j, ref_j) and np.array_equal(d, ref_d)


def test_an_ik_task_is_solved_without_scipy_integrate():
    pytest.importorskip("pinocchio")
    code = ("import sys; from alcpso import cli; cli.main(['solve', '--env', 'data/problems/ur5_polyline.toml', "
            "'--kt', '1', '--json']); print(sorted(m for m in ('scipy.integrate', 'scipy.spatial', 'scipy.optimize') "
            "if m in sys.modules), file=sys.stderr)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and out.stderr.strip().splitlines()[-1] == "[]", out.stderr
