"""Serial arms with revolute joints behind one interface: a planar arm, a Denavit-Hartenberg table
and a URDF file (through Pinocchio).

Every model has ``joints``, ``dimension`` (2 for a planar tip, 3 in space), ``forward(q)`` (...,
dimension), ``joint_positions(q)`` (..., joints + 1, dimension) base first, ``jacobian(q)`` (...,
dimension, joints) in mm/rad, and ``orientation(q)`` / ``angular_jacobian(q)``: a planar arm's absolute
tip angle (..., 1) and (..., 1, joints), a spatial arm's rotation (..., 3, 3) and angular-velocity
Jacobian (..., 3, joints), both in the base frame. Angles are radians, lengths millimetres, and every
call broadcasts over leading batch dimensions, so the IK, the accuracy, the figures and the recordings
never ask which kind of arm they hold.

Planar: angles are relative (joint k turns link k against link k-1), so the absolute link angles are
the cumulative sums c_k = q_1 + ... + q_k, as in the paper's Figure 1. The URDF arm is in
``models.urdf_arm``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import schema
from ..base.errors import InputError
from .urdf_arm import URDFArm


@dataclass(frozen=True)
class PlanarArm:
    """Link lengths in mm, base first; the number of links is the number of joints."""

    link_lengths_mm: tuple[float, ...]

    def __post_init__(self) -> None:
        lengths = tuple(float(v) for v in self.link_lengths_mm)
        if not lengths or any(not np.isfinite(v) or v <= 0 for v in lengths):
            raise ValueError(f"link lengths must be positive and finite, got {self.link_lengths_mm!r}")
        object.__setattr__(self, "link_lengths_mm", lengths)

    @classmethod
    def from_environment(cls, robot: schema.Robot) -> PlanarArm:
        return cls(tuple(robot.link_lengths_mm))

    @property
    def joints(self) -> int:
        return len(self.link_lengths_mm)

    dimension = 2

    @property
    def reach_mm(self) -> float:
        """No tip point is farther than this from the base."""
        return float(sum(self.link_lengths_mm))

    def orientation(self, q) -> np.ndarray:
        """Absolute angle of the last link (..., 1), radians."""
        return self._absolute(q)[..., -1:]

    def angular_jacobian(self, q) -> np.ndarray:
        """d(orientation)/dq (..., 1, L): every joint turns the last link one for one."""
        q = np.asarray(q, dtype=float)
        self._absolute(q)
        return np.ones(q.shape[:-1] + (1, self.joints))

    def _absolute(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape[-1:] != (self.joints,):
            raise ValueError(f"expected joint angles with last dimension {self.joints}, got shape {q.shape}")
        return np.cumsum(q, axis=-1)

    def forward(self, q) -> np.ndarray:
        """End-effector position (..., 2) in mm."""
        c = self._absolute(q)
        lengths = np.asarray(self.link_lengths_mm)
        return np.stack([(lengths * np.cos(c)).sum(-1), (lengths * np.sin(c)).sum(-1)], axis=-1)

    def joint_positions(self, q) -> np.ndarray:
        """Base, every joint and the tip, (..., L + 1, 2) in mm: the polyline that draws the arm."""
        c = self._absolute(q)
        lengths = np.asarray(self.link_lengths_mm)
        links = np.stack([lengths * np.cos(c), lengths * np.sin(c)], axis=-1)   # (..., L, 2)
        zero = np.zeros(links.shape[:-2] + (1, 2))
        return np.concatenate([zero, np.cumsum(links, axis=-2)], axis=-2)

    def kinematics(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Tip, orientation, tip Jacobian and angular Jacobian at one configuration (the IK's step)."""
        return self.forward(q), self.orientation(q), self.jacobian(q), self.angular_jacobian(q)

    def jacobian(self, q) -> np.ndarray:
        """d(tip)/dq, (..., 2, L) in mm/rad.

        Joint k moves every link from k outwards, so its column is the sum of the perpendiculars of
        links k..L: a reversed cumulative sum, exact and cheap.
        """
        c = self._absolute(q)
        lengths = np.asarray(self.link_lengths_mm)
        dx = -lengths * np.sin(c)
        dy = lengths * np.cos(c)
        tail_x = np.flip(np.cumsum(np.flip(dx, -1), -1), -1)
        tail_y = np.flip(np.cumsum(np.flip(dy, -1), -1), -1)
        return np.stack([tail_x, tail_y], axis=-2)


def _spatial_reach(arm) -> float:
    """Sum of the distances between consecutive joint origins: constant for a revolute chain, so no
    tip point is farther than this from the first joint."""
    p = arm.joint_positions(np.zeros(arm.joints))
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


@dataclass(frozen=True)
class DHArm:
    """Standard Denavit-Hartenberg arm: rows (a_mm, alpha_deg, d_mm, theta_offset_deg), one per joint.

    Joint i turns about z_(i-1) by q_i + theta_offset_i, then translates d_i along z_(i-1), a_i along
    the new x and rotates alpha_i about it: A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i). The base frame is
    frame 0; the tip is the origin of frame n.
    """

    rows: tuple[tuple[float, float, float, float], ...]

    def __post_init__(self) -> None:
        rows = tuple(tuple(float(v) for v in r) for r in self.rows)
        if not rows or any(len(r) != 4 for r in rows) or not np.all(np.isfinite(rows)):
            raise ValueError(f"DH rows must be finite [a_mm, alpha_deg, d_mm, theta_offset_deg], got {self.rows!r}")
        object.__setattr__(self, "rows", rows)

    @classmethod
    def from_environment(cls, robot: schema.Robot) -> DHArm:
        return cls(tuple(robot.dh))

    @property
    def joints(self) -> int:
        return len(self.rows)

    dimension = 3

    @property
    def reach_mm(self) -> float:
        return _spatial_reach(self)

    def frames(self, q) -> np.ndarray:
        """Frames 0..n in the base frame, (..., n + 1, 4, 4)."""
        q = np.asarray(q, dtype=float)
        if q.shape[-1:] != (self.joints,):
            raise ValueError(f"expected joint angles with last dimension {self.joints}, got shape {q.shape}")
        a, alpha, d, offset = (np.asarray(c) for c in zip(*self.rows))
        th = q + np.deg2rad(offset)
        ct, st = np.cos(th), np.sin(th)
        ca, sa = np.cos(np.deg2rad(alpha)), np.sin(np.deg2rad(alpha))
        zero, one = np.zeros_like(th), np.ones_like(th)
        A = np.stack([np.stack([ct, -st * ca, st * sa, a * ct], -1),
                      np.stack([st, ct * ca, -ct * sa, a * st], -1),
                      np.stack([zero, sa + zero, ca + zero, d + zero], -1),
                      np.stack([zero, zero, zero, one], -1)], -2)          # (..., n, 4, 4)
        out = [np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4))]
        for i in range(self.joints):                  # the chain product: one matmul per joint
            out.append(out[-1] @ A[..., i, :, :])
        return np.stack(out, axis=-3)

    def forward(self, q) -> np.ndarray:
        return self.frames(q)[..., -1, :3, 3]

    def joint_positions(self, q) -> np.ndarray:
        return self.frames(q)[..., :, :3, 3]

    def orientation(self, q) -> np.ndarray:
        return self.frames(q)[..., -1, :3, :3]

    def _geometric(self, q) -> tuple[np.ndarray, np.ndarray]:
        F = self.frames(q)
        z = F[..., :-1, :3, 2]                                  # joint axes z_0..z_(n-1)
        o = F[..., :-1, :3, 3]
        tip = F[..., -1:, :3, 3]
        return np.swapaxes(np.cross(z, tip - o), -1, -2), np.swapaxes(z, -1, -2)

    def kinematics(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Tip, orientation, tip Jacobian and angular Jacobian from one chain product (the IK's step)."""
        F = self.frames(q)
        z, o, tip = F[..., :-1, :3, 2], F[..., :-1, :3, 3], F[..., -1, :3, 3]
        return tip, F[..., -1, :3, :3], np.swapaxes(np.cross(z, tip[..., None, :] - o), -1, -2), np.swapaxes(z, -1, -2)

    def jacobian(self, q) -> np.ndarray:
        """Column i = z_(i-1) × (tip − o_(i-1)), (..., 3, n) mm/rad."""
        return self._geometric(q)[0]

    def angular_jacobian(self, q) -> np.ndarray:
        """Column i = z_(i-1), (..., 3, n)."""
        return self._geometric(q)[1]


def from_environment(robot: schema.Robot):
    """The arm of an environment's ``[robot]`` section.

    Parameters
    ----------
    robot : alcpso.schema.Robot
        The validated section; ``model`` picks the kind ("planar", "dh" or "urdf").

    Returns
    -------
    PlanarArm, DHArm or URDFArm

    Examples
    --------
    >>> import numpy as np
    >>> from alcpso.models import robot
    >>> from alcpso.task import environment
    >>> arm = robot.from_environment(environment.load().robot)
    >>> arm.joints, arm.dimension, np.round(arm.forward(np.deg2rad([30.0, -49.03, -38.27])))
    (3, 2, array([4000.,   -0.]))
    """
    if robot.model == "planar":
        return PlanarArm.from_environment(robot)
    if robot.model == "dh":
        return DHArm.from_environment(robot)
    if robot.model == "urdf":
        return URDFArm.from_environment(robot)
    raise InputError(f"[robot] model must be planar, dh or urdf, got {robot.model!r}")


def joint_names(robot: schema.Robot | None) -> list[str] | None:
    """The URDF chain's joint names, base first, which a controller knows its joints by; None for an arm
    without names (planar, DH, or no ``[robot]``), whose joints go by their numbers."""
    if robot is None or robot.model != "urdf":
        return None
    from .urdf import urdf_chain

    return urdf_chain(robot.urdf, robot.base_link, robot.tip_link)
