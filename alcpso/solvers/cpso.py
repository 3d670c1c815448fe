"""PSO with constriction factor (paper §3.1, eqs. 2-3; Clerc and Kennedy 2002) on a vectorised function.

``F(X)`` takes the whole swarm, X of shape (P, d), and returns the values (P,) - or a pair
(values, aux) with aux (P, a) per-particle extras that are carried along with the global best (the
augmented-Lagrange loop passes objective and max violation this way, to record their history). One
call of F per iteration; no Python loop over particles or dimensions. Randomness comes only from the
``numpy.random.Generator`` passed in.

Choices where the paper is silent (measured in the report; see also environment.toml):

- initial positions: uniform in the box unless the caller passes its own (the caller knows where the
  feasible region lies, e.g. ALCPSO's simplex sum(h) <= T_m);
- initial velocities: v0 = velocity0 * (U(lo, hi) - x0), a random vector towards a random point of
  the box (SPSO 2011's choice for velocity0 = 1, so no particle starts by flying out of the box);
  default 0, particles start at rest (Engelbrecht 2012; measured best here, see environment.toml);
- speed limit |v| <= hi - lo per dimension (Eberhart and Shi 2000 recommend vmax = range together with
  the constriction factor);
- box edge: "absorb" (default): a coordinate that leaves the box is set on the edge and its velocity
  set to zero, so no point outside is ever evaluated (h must stay > 0) and the particle is not
  thrown back from a constraint that may be active at the optimum; "reflect" mirrors the position and
  reverses the velocity; "clamp" clips the position and keeps the velocity.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..schema import EDGES


def constriction(c1: float, c2: float) -> float:
    """chi = 2 / |2 - phi - sqrt(phi^2 - 4 phi)|, phi = c1 + c2 > 4 (eq. 2); 0.7298 for 2.05 + 2.05."""
    phi = c1 + c2
    if phi <= 4.0:
        raise ValueError(f"the constriction factor needs c1 + c2 > 4, got {phi:g}")
    return 2.0 / abs(2.0 - phi - math.sqrt(phi * phi - 4.0 * phi))


@dataclass(frozen=True)
class Swarm:
    """The outcome of one CPSO run: the global best, and its value per iteration."""

    x: np.ndarray            # (d,) global best position
    value: float             # F at x
    aux: np.ndarray          # (a,) extras that F returned with x (empty if F returns values only)
    best_value: np.ndarray   # (iterations,) global best after each iteration
    best_aux: np.ndarray     # (iterations, a)
    nit: int
    nfev: int


def _call(F, X):
    out = F(X)
    if isinstance(out, tuple):
        values, aux = out
        aux = np.asarray(aux, dtype=float).reshape(X.shape[0], -1)
    else:
        values, aux = out, np.empty((X.shape[0], 0))
    values = np.asarray(values, dtype=float)
    return np.where(np.isnan(values), np.inf, values), aux


def cpso(F: Callable, lo, hi, *, particles: int, iterations: int, rng: np.random.Generator,
         c1: float = 2.05, c2: float = 2.05, x0: np.ndarray | None = None,
         carry: np.ndarray | None = None, velocity0: float = 0.0, edge: str = "absorb",
         vmax: float = 1.0) -> Swarm:
    """Minimise F over the box [lo, hi] with ``particles`` particles for ``iterations`` updates (eq. 3).

    x0: (particles, d) initial positions (default uniform in the box); carry: points (c, d) that
    replace the first c particles (ALCPSO step 4: the previous generation's best); vmax: the speed
    limit as a fraction of the box width. The initial swarm costs one call of F, each iteration one
    more.
    """
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    if lo.shape != hi.shape or lo.ndim != 1 or not np.all(hi > lo):
        raise ValueError("the box needs 1-d lo < hi of the same length")
    if edge not in EDGES:
        raise ValueError(f"edge must be one of {', '.join(EDGES)}, got {edge!r}")
    chi = constriction(c1, c2)
    P, d = particles, lo.size
    span = hi - lo
    vlim = vmax * span
    X = lo + span * rng.random((P, d)) if x0 is None else np.clip(np.array(x0, dtype=float), lo, hi)
    if carry is not None:
        carry = np.atleast_2d(carry)
        X[:len(carry)] = np.clip(carry, lo, hi)
    V = velocity0 * (lo + span * rng.random((P, d)) - X)

    f, aux = _call(F, X)
    pbest, pf = X.copy(), f.copy()
    i = int(np.argmin(pf))
    gbest, gf, gaux = pbest[i].copy(), pf[i], aux[i].copy()
    best_value = np.empty(iterations)
    best_aux = np.empty((iterations, aux.shape[1]))
    for k in range(iterations):
        r = rng.random((2, P, d))
        V = chi * (V + c1 * r[0] * (pbest - X) + c2 * r[1] * (gbest - X))
        np.clip(V, -vlim, vlim, out=V)
        X = X + V
        out = (X < lo) | (X > hi)
        if out.any():
            if edge == "reflect":
                X = np.where(X < lo, 2 * lo - X, np.where(X > hi, 2 * hi - X, X))
                V = np.where(out, -V, V)
                np.clip(X, lo, hi, out=X)         # a reflection farther than the box is wide
            else:
                np.clip(X, lo, hi, out=X)
                if edge == "absorb":
                    V[out] = 0.0
        f, aux = _call(F, X)
        better = f < pf
        pbest[better] = X[better]
        pf[better] = f[better]
        i = int(np.argmin(pf))
        if pf[i] < gf:
            gbest, gf, gaux = pbest[i].copy(), pf[i], aux[i].copy()   # i improved just now
        best_value[k] = gf
        best_aux[k] = gaux
    return Swarm(x=gbest, value=float(gf), aux=gaux, best_value=best_value, best_aux=best_aux,
                 nit=iterations, nfev=P * (iterations + 1))
