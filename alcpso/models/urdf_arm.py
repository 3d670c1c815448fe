"""A URDF arm: the chain ``base_link`` → ``tip_link`` of a URDF file, with Pinocchio's kinematics,
behind the interface of ``models.robot`` (whose ``from_environment`` builds it).

One configuration (the IK's step) goes through Pinocchio. Many configurations at once (the path
deviation's 1 kHz samples) go through the chain product written here on whole arrays: each chain
joint's placement in its parent (Pinocchio's ``jointPlacements``) times its rotation about its axis,
the tip's frame at the end; tests/test_robot_ik.py holds the two equal.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .. import schema
from ..base.errors import InputError
from .urdf import _chain, quiet_urdfdom, read_urdf

_MM = np.array([[1.0, 1.0, 1.0, 1000.0]] * 3 + [[0.0, 0.0, 0.0, 1.0]])     # a placement's metres to mm


_BUILT: dict = {}            # (file, size, mtime, base, tip) -> URDFArm, for ``URDFArm.from_environment``
_BUILT_MAX = 4


class URDFArm:
    """The chain ``base_link`` → ``tip_link`` of a URDF file, with Pinocchio's kinematics.

    The URDF's metres become millimetres; positions and axes are in the base link's frame. Joints of
    the file outside the chain stay at their neutral configuration. ``joint_positions`` are the
    origins of the chain's joints, then the tip.
    """

    def __init__(self, path, base_link: str, tip_link: str):
        try:
            import pinocchio as pin
        except ImportError:
            raise InputError('[robot] model = "urdf" needs Pinocchio: pip install "alcpso[robots]"') from None
        self.path, self.base_link, self.tip_link = str(path), base_link, tip_link
        try:
            urdf = read_urdf(path)
            names = _chain(urdf, Path(path), base_link, tip_link)
            xml = urdf.data.decode("utf-8")
        except (ValueError, UnicodeDecodeError) as e:
            raise InputError(f"[robot] urdf: {e}") from None
        self._pin = pin
        with quiet_urdfdom() as said:            # urdfdom writes its C++ complaints on stderr (fd 2)
            try:
                self.model = pin.buildModelFromXML(xml)          # the bytes checked above, not the path again
                error = None
            except (ValueError, RuntimeError) as e:
                error = " ".join(str(e).split())
        if error is not None:
            why = f"{error}; {said()}" if said() else error
            raise InputError(f"[robot] urdf {self.path}: Pinocchio refused it ({why})") from None
        self.data = self.model.createData()
        self._x = None                                    # the configuration ``data`` holds (``_at``)
        self._batch = False                               # inside a batch of configurations (``_each``)
        ids = [self.model.getJointId(n) for n in names]
        self._iq = [self.model.joints[i].idx_q for i in ids]
        self._iv = [self.model.joints[i].idx_v for i in ids]
        self._nq = [self.model.joints[i].nq for i in ids]      # 2 for a continuous joint (cos, sin)
        self._joint_ids = ids
        self._tip = self._body_frame(tip_link)
        self._base = self._body_frame(base_link)
        self.joint_names = tuple(names)

    def _body_frame(self, link: str) -> int:
        """The frame of the link itself: a joint of the same name, or a root link named ``universe``
        (Pinocchio's own root), has a frame of that name too."""
        return self.model.getFrameId(link, self._pin.FrameType.BODY)

    @classmethod
    def from_environment(cls, robot: schema.Robot) -> URDFArm:
        """The arm of ``[robot]``, built once per file as it is on disk (path, size and modification time):
        the IK, the path deviation and the recording of one command each asked Pinocchio to parse the
        same URDF again (4 parses, 0.1 s, in ``solve`` on ur5_torque). Pinocchio's ``data`` is then shared
        by its users in turn; every parallel run here is a process of its own."""
        try:
            st = os.stat(robot.urdf)
            key = (os.path.realpath(robot.urdf), st.st_size, st.st_mtime_ns, robot.base_link, robot.tip_link)
        except OSError:
            return cls(robot.urdf, robot.base_link, robot.tip_link)       # says what is wrong with the path
        arm = _BUILT.pop(key, None) or cls(robot.urdf, robot.base_link, robot.tip_link)
        _BUILT[key] = arm                                                  # the most recent last
        while len(_BUILT) > _BUILT_MAX:
            _BUILT.pop(next(iter(_BUILT)))
        return arm

    @property
    def joints(self) -> int:
        return len(self._iq)

    dimension = 3

    @property
    def reach_mm(self) -> float:
        p = self.joint_positions(np.zeros(self.joints))      # joint origins do not move on a revolute chain
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())

    def _config(self, q) -> np.ndarray:
        x = self._pin.neutral(self.model)
        for i, nq, v in zip(self._iq, self._nq, q):
            if nq == 1:
                x[i] = v
            else:
                x[i], x[i + 1] = np.cos(v), np.sin(v)
        return x

    def _each(self, q, one, shape):
        q = np.asarray(q, dtype=float)
        if q.shape[-1:] != (self.joints,):
            raise ValueError(f"expected joint angles with last dimension {self.joints}, got shape {q.shape}")
        if q.ndim == 1:                      # one configuration: the IK's right-hand side, thousands of times
            return np.asarray(one(self._config(q)), dtype=float).reshape(shape)
        X = self._configs(q.reshape(-1, self.joints))
        out = np.empty((X.shape[0],) + shape)
        self._batch = True                   # every row is new: no comparison with the last one
        try:
            for k, x in enumerate(X):        # Pinocchio takes one configuration at a time
                out[k] = one(x)
        finally:
            self._batch, self._x = False, None
        return out.reshape(q.shape[:-1] + shape)

    def _configs(self, flat) -> np.ndarray:
        """Pinocchio configurations (S, nq) of joint angles (S, N), radians, built on whole arrays."""
        X = np.tile(self._pin.neutral(self.model), (flat.shape[0], 1))
        iq, nq = np.asarray(self._iq), np.asarray(self._nq)
        one = nq == 1
        X[:, iq[one]] = flat[:, one]
        X[:, iq[~one]], X[:, iq[~one] + 1] = np.cos(flat[:, ~one]), np.sin(flat[:, ~one])
        return X

    def _at(self, x) -> None:
        """Kinematics and joint Jacobians at configuration x in one Pinocchio pass, skipped when ``data``
        holds x already: the IK asks for the tip's position, orientation and Jacobians at one q in turn."""
        if not self._batch and self._x is not None and np.array_equal(self._x, x):
            return
        pin = self._pin
        pin.computeJointJacobians(self.model, self.data, x)
        pin.updateFramePlacements(self.model, self.data)
        self._x = None if self._batch else x.copy()

    def _tip_placement(self, x):
        self._at(x)
        return self.data.oMf[self._base].actInv(self.data.oMf[self._tip])

    def _placements(self, x):
        self._at(x)
        base = self.data.oMf[self._base]
        return base, [base.actInv(self.data.oMi[i]) for i in self._joint_ids], base.actInv(self.data.oMf[self._tip])

    def _chain_plan(self):
        """What the batched chain product needs, from Pinocchio's model at the neutral configuration:
        per chain joint its parent (an earlier chain joint, or a constant placement), its placement
        in the parent and its unit axis; the tip's frame in its joint; the base's placement. None
        when a joint is not a plain revolute one (then every configuration goes through Pinocchio)."""
        if getattr(self, "_plan", False) is not False:
            return self._plan
        pin, m = self._pin, self.model
        d = m.createData()
        pin.framesForwardKinematics(m, d, pin.neutral(m))
        axes = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
        steps, plan = [], None
        for j in self._joint_ids:
            kind = m.joints[j].shortname()
            if kind in ("JointModelRevoluteUnaligned", "JointModelRevoluteUnboundedUnaligned"):
                try:
                    axis = np.asarray(m.joints[j].extract().axis, dtype=float)
                except AttributeError:                 # a Pinocchio without extract(): one at a time
                    break
            elif kind[:-1] in ("JointModelR", "JointModelRUB") and kind[-1] in axes:
                axis = np.array(axes[kind[-1]])
            else:
                break
            p = m.parents[j]
            parent = self._joint_ids.index(p) if p in self._joint_ids else d.oMi[p].homogeneous
            steps.append((parent, m.jointPlacements[j].homogeneous, axis / np.linalg.norm(axis)))
        else:
            tip, base = m.frames[self._tip], d.oMf[self._base]
            if tip.parentJoint in self._joint_ids:
                plan = (steps, self._joint_ids.index(tip.parentJoint), tip.placement.homogeneous,
                        np.linalg.inv(base.homogeneous))
        self._plan = plan
        return plan

    def _batch_tips(self, flat) -> np.ndarray | None:
        """Tip placements (S, 4, 4) in the base frame, metres, of joint angles (S, N), on whole arrays."""
        plan = self._chain_plan()
        if plan is None:
            return None
        kept = getattr(self, "_last_batch", None)       # the deviation asks for tips, then orientations
        if kept is not None and kept[0].shape == flat.shape and np.array_equal(kept[0], flat):
            return kept[1]
        steps, last, tip, base_inv = plan
        c, s = np.cos(flat), np.sin(flat)
        placed = []
        for k, (parent, M, a) in enumerate(steps):
            K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
            R = np.eye(4) + np.zeros((flat.shape[0], 1, 1))             # Rodrigues: I + sin K + (1 - cos) K²
            R[:, :3, :3] += s[:, k, None, None] * K + (1.0 - c[:, k])[:, None, None] * (K @ K)
            above = placed[parent] if isinstance(parent, int) else parent
            placed.append(above @ M @ R)
        out = base_inv @ placed[last] @ tip
        self._last_batch = (flat.copy(), out)
        return out

    def forward(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.ndim > 1 and (T := self._batch_tips(q.reshape(-1, self.joints))) is not None:
            return 1000.0 * T[:, :3, 3].reshape(q.shape[:-1] + (3,))
        return self._each(q, lambda x: 1000.0 * self._tip_placement(x).translation, (3,))

    def joint_positions(self, q) -> np.ndarray:
        def one(x):
            _, joints, tip = self._placements(x)
            return 1000.0 * np.array([m.translation for m in joints] + [tip.translation])
        return self._each(q, one, (self.joints + 1, 3))

    def orientation(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.ndim > 1 and (T := self._batch_tips(q.reshape(-1, self.joints))) is not None:
            return T[:, :3, :3].reshape(q.shape[:-1] + (3, 3))
        return self._each(q, lambda x: self._tip_placement(x).rotation, (3, 3))

    def link_placements(self, q, links) -> np.ndarray:
        """Homogeneous 4 x 4 placements of the named links in the base link's frame (translation in mm),
        shape (..., len(links), 4, 4): where a recording draws each link's visual geometry."""
        ids = [self._body_frame(name) for name in links]

        def one(x):
            base, _, _ = self._placements(x)
            return np.array([base.actInv(self.data.oMf[i]).homogeneous for i in ids]) * _MM

        return self._each(q, one, (len(ids), 4, 4))

    def _jac6(self, x) -> np.ndarray:
        pin = self._pin
        self._at(x)
        J = pin.getFrameJacobian(self.model, self.data, self._tip, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        Rb = self.data.oMf[self._base].rotation.T          # world axes -> base axes
        J = J[:, self._iv]
        return np.vstack([1000.0 * Rb @ J[:3], Rb @ J[3:]])

    def kinematics(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Tip (mm), orientation, tip Jacobian and angular Jacobian at one configuration, from one
        Pinocchio pass: the IK's right-hand side needs all four at every step."""
        x = self._config(np.asarray(q, dtype=float))
        tip = self._tip_placement(x)
        J = self._jac6(x)
        return 1000.0 * tip.translation, tip.rotation, J[:3], J[3:]

    def jacobian(self, q) -> np.ndarray:
        return self._each(q, lambda x: self._jac6(x)[:3], (3, self.joints))

    def angular_jacobian(self, q) -> np.ndarray:
        return self._each(q, lambda x: self._jac6(x)[3:], (3, self.joints))


