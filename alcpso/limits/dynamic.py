"""The families that need the arm's dynamics: joint torque limits and the energy term of the objective.

Torque is not piecewise polynomial (it is RNEA of the spline's q, q̇, q̈), so it is sampled: at
``torques.POINTS`` points per interval for the smooth rows and the NLP rows, each held to ``MARGIN``
times its limit; the exact check of ``evaluate`` then confirms, at 1 kHz, every interval whose samples
come near the limit (see :class:`Torque`).
"""

from __future__ import annotations

import numpy as np

from . import Batch, Columns, Family, unit_rows


class Torque(Family):
    """|τ_j(t)| <= T_j."""

    def columns(self, problem) -> Columns:
        return Columns(tuple(f"torque[q{j + 1}]" for j in range(problem.joints)), "N m",
                       tuple(map(float, problem.limits.torque_nm)))

    def check(self, batch: Batch) -> np.ndarray:
        tau = batch.torques[0]
        return np.abs(tau).max(axis=(1, 2)) - np.asarray(batch.problem.limits.torque_nm)

    def smooth(self, b: Batch):
        from ..torques import MARGIN

        T = MARGIN * np.asarray(b.problem.limits.torque_nm)
        tau, _, dtau, _ = b.torques
        x = (tau / T).reshape(b.P, -1)
        dx = (dtau / T[:, None]).reshape(b.P, -1, b.n) if b.jacobian else None
        return unit_rows(x, dx)


class Energy(Family):
    """k_e times the integral of the summed squared torques (N² m² s), a term of the objective."""

    part = "energy"

    def part_value(self, batch: Batch) -> np.ndarray:
        return batch.torques[1]

    def objective(self, batch: Batch) -> np.ndarray:
        return batch.problem.k_e * batch.torques[1]

    def smooth_objective(self, b: Batch):
        _, energy, _, denergy = b.torques
        k_e = b.problem.k_e
        return k_e * energy, (k_e * denergy if b.jacobian else None)
