"""DOP853 (the explicit Runge-Kutta method of order 8 of Hairer, Nørsett and Wanner), stepped and
interpolated as ``scipy.integrate.solve_ivp(..., method="DOP853", dense_output=True)`` does it, for the
IK, without importing ``scipy.integrate``.

Why: that import pulls in scipy.special and scipy.optimize, 0.45 s of a 1.5 s ``alcpso solve`` on an IK
task (``python -X importtime``), for one integrator. This is SciPy's algorithm line for line (its step
control, error norm, first step, dense output and segment choice; SciPy is BSD-3-Clause) on SciPy's own
coefficients, read from SciPy's file: ``tests/test_ode.py`` compares every step, every right-hand side
call and every interpolated value with ``solve_ivp``'s, bit for bit. Events, ``t_eval``, complex y and
backward integration are not needed here and not written.
"""

from __future__ import annotations

import importlib.util
import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SAFETY = 0.9
MIN_FACTOR = 0.2            # the least factor a rejected step is cut by
MAX_FACTOR = 10.0           # the most an accepted step grows by
EPS = np.finfo(float).eps
TOO_SMALL_STEP = "Required step size is less than spacing between numbers."
REACHED = "The solver successfully reached the end of the integration interval."


def _coefficients():
    """SciPy's dop853_coefficients module, loaded from its file alone (it needs only numpy); where SciPy
    keeps it elsewhere, imported the usual way."""
    spec = importlib.util.find_spec("scipy")
    for root in (spec.submodule_search_locations or []) if spec is not None else []:
        path = Path(root) / "integrate" / "_ivp" / "dop853_coefficients.py"
        if path.is_file():
            loaded = importlib.util.spec_from_file_location("alcpso_dop853_coefficients", path)
            module = importlib.util.module_from_spec(loaded)
            loaded.loader.exec_module(module)
            return module
    from scipy.integrate._ivp import dop853_coefficients

    return dop853_coefficients


@dataclass
class Solution:
    """What the IK reads of ``solve_ivp``'s result: the steps (t, y (n, steps)), the dense output ``sol``."""

    t: np.ndarray
    y: np.ndarray
    sol: Interpolant | None
    success: bool
    message: str
    nfev: int


class _Dense:
    """One step's interpolant (SciPy's Dop853DenseOutput)."""

    def __init__(self, t_old: float, t: float, y_old: np.ndarray, F: np.ndarray):
        self.t_old, self.h, self.F, self.y_old = t_old, t - t_old, F, y_old

    def __call__(self, t):
        t = np.asarray(t)
        x = (t - self.t_old) / self.h
        if t.ndim == 0:
            y = np.zeros_like(self.y_old)
        else:
            x = x[:, None]
            y = np.zeros((len(x), len(self.y_old)), dtype=self.y_old.dtype)
        for i, f in enumerate(reversed(self.F)):
            y += f
            if i % 2 == 0:
                y *= x
            else:
                y *= 1 - x
        y += self.y_old
        return y.T


class _Constant:
    """y, whatever t (SciPy's ConstantDenseOutput)."""

    def __init__(self, y: np.ndarray):
        self.y = y

    def __call__(self, t):
        t = np.asarray(t)
        return self.y if t.ndim == 0 else np.repeat(self.y[:, None], t.shape[0], axis=1)


class Interpolant:
    """The steps' interpolants over [t0, t1] (SciPy's OdeSolution, ascending): y (n, len(t)) at times t."""

    def __init__(self, ts: np.ndarray, pieces: list):
        self.ts, self.pieces = np.asarray(ts), pieces

    def __call__(self, t):
        t = np.asarray(t)
        last = len(self.pieces) - 1
        if t.ndim == 0:
            return self.pieces[min(max(int(np.searchsorted(self.ts, t, side="left")) - 1, 0), last)](t)
        order = np.argsort(t)
        reverse = np.empty_like(order)
        reverse[order] = np.arange(order.shape[0])
        t_sorted = t[order]
        segments = np.clip(np.searchsorted(self.ts, t_sorted, side="left") - 1, 0, last)
        ys, start = [], 0
        for segment, group in itertools.groupby(segments):
            end = start + len(list(group))
            ys.append(self.pieces[segment](t_sorted[start:end]))
            start = end
        return np.hstack(ys)[:, reverse]


def dop853(fun, t0: float, t1: float, y0, rtol: float, atol: float) -> Solution:
    """Integrate y' = fun(t, y) from t0 to t1 > t0, as solve_ivp(fun, (t0, t1), y0, method="DOP853",
    rtol=rtol, atol=atol, dense_output=True)."""
    c = _COEFFICIENTS
    stages = c.N_STAGES
    A, B, C = c.A[:stages, :stages], c.B, c.C[:stages]
    A_extra, C_extra = c.A[stages + 1:], c.C[stages + 1:]
    t0, t1 = float(t0), float(t1)
    y = np.asarray(y0).astype(float, copy=False)
    calls = [0]

    def f_of(t, x):
        calls[0] += 1
        return np.asarray(fun(t, x), dtype=float)

    rtol = np.maximum(rtol, 100 * EPS) if np.any(rtol < 100 * EPS) else rtol
    atol = np.asarray(atol)
    direction = np.sign(t1 - t0) if t1 != t0 else 1
    f = f_of(t0, y)
    h_abs = _first_step(f_of, t0, y, t1, f, direction, order=7, rtol=rtol, atol=atol)
    K_ext = np.empty((c.N_STAGES_EXTENDED, y.size))
    K = K_ext[:stages + 1]
    exponent = -1 / (7 + 1)
    t, ts, ys, pieces, message = t0, [t0], [y], [], REACHED
    if y.size == 0 or t0 == t1:                       # nothing to integrate: y stays
        return Solution(np.array([t0, t1]), np.vstack([y, y]).T, Interpolant([t0, t1], [_Constant(y)]), True,
                        message, calls[0])
    while True:
        min_step = 10 * np.abs(np.nextafter(t, direction * np.inf) - t)
        h_abs = min_step if h_abs < min_step else h_abs
        accepted = rejected = False
        while not accepted:
            if h_abs < min_step:
                return Solution(np.array(ts), np.vstack(ys).T, Interpolant(ts, pieces) if pieces else None,
                                False, TOO_SMALL_STEP, calls[0])
            h = h_abs * direction
            t_new = t + h
            if direction * (t_new - t1) > 0:
                t_new = t1
            h = t_new - t
            h_abs = np.abs(h)
            K[0] = f
            for s, (a, cs) in enumerate(zip(A[1:], C[1:]), start=1):
                K[s] = f_of(t + cs * h, y + np.dot(K[:s].T, a[:s]) * h)
            y_new = y + h * np.dot(K[:-1].T, B)
            f_new = f_of(t + h, y_new)
            K[-1] = f_new
            scale = atol + np.maximum(np.abs(y), np.abs(y_new)) * rtol
            err = _error_norm(K, h, scale, c)
            if err < 1:
                factor = MAX_FACTOR if err == 0 else min(MAX_FACTOR, SAFETY * err ** exponent)
                h_abs *= min(1, factor) if rejected else factor
                accepted = True
            else:
                h_abs *= max(MIN_FACTOR, SAFETY * err ** exponent)
                rejected = True
        t_old, y_old, f_old = t, y, K[0].copy()
        t, y, f = t_new, y_new, f_new
        for s, (a, cs) in enumerate(zip(A_extra, C_extra), start=stages + 1):      # the dense output
            K_ext[s] = f_of(t_old + cs * h, y_old + np.dot(K_ext[:s].T, a[:s]) * h)
        F = np.empty((c.INTERPOLATOR_POWER, y.size))
        delta = y - y_old
        F[0] = delta
        F[1] = h * f_old - delta
        F[2] = 2 * delta - h * (f + f_old)
        F[3:] = h * np.dot(c.D, K_ext)
        if len(ts) > 1 and ts[-1] == t:
            continue
        pieces.append(_Dense(t_old, t, y_old, F))
        ts.append(t)
        ys.append(y)
        if direction * (t - t1) >= 0:
            break
    return Solution(np.array(ts), np.vstack(ys).T, Interpolant(ts, pieces) if pieces else None, True, message,
                    calls[0])


def _first_step(fun, t0, y0, t_bound, f0, direction, order, rtol, atol) -> float:
    """SciPy's select_initial_step (Hairer, Nørsett, Wanner, Sec. II.4), max_step unbounded."""
    if y0.size == 0:
        return np.inf
    length = abs(t_bound - t0)
    if length == 0.0:
        return 0.0
    scale = atol + np.abs(y0) * rtol
    d0, d1 = _rms(y0 / scale), _rms(f0 / scale)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, length)
    f1 = fun(t0 + h0 * direction, y0 + h0 * direction * f0)
    d2 = _rms((f1 - f0) / scale) / h0
    h1 = max(1e-6, h0 * 1e-3) if d1 <= 1e-15 and d2 <= 1e-15 else (0.01 / max(d1, d2)) ** (1 / (order + 1))
    return min(100 * h0, h1, length, np.inf)


def _rms(x) -> float:
    return np.linalg.norm(x) / x.size ** 0.5


def _error_norm(K, h, scale, c) -> float:
    """DOP853's error estimate: the 5th- and 3rd-order estimates blended, RMS over the components."""
    err5 = np.dot(K.T, c.E5) / scale
    err3 = np.dot(K.T, c.E3) / scale
    err5_2, err3_2 = np.linalg.norm(err5) ** 2, np.linalg.norm(err3) ** 2
    if err5_2 == 0 and err3_2 == 0:
        return 0.0
    return np.abs(h) * err5_2 / np.sqrt((err5_2 + 0.01 * err3_2) * len(scale))


_COEFFICIENTS = _coefficients()
