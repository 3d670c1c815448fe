"""Joint torques of a URDF arm along a trajectory: τ = RNEA(q, q̇, q̈) through Pinocchio, with gravity and
a payload, and their derivatives for the torque constraints of the problem.

A trajectory is in degrees (q, q̇, q̈ in deg, deg/s, deg/s²); torques are in N m. Pinocchio evaluates one
configuration per C++ call, so a batch is a loop over samples (each a single call for the whole chain);
everything around it (the configurations, the unit changes, the chain rule) is done on whole arrays.
"""

from __future__ import annotations

import os

import numpy as np

from ..base.errors import InputError

DEG = np.pi / 180.0


class ArmDynamics:
    """The inverse dynamics of the chain of a :class:`alcpso.models.robot.URDFArm`.

    Parameters
    ----------
    arm : URDFArm
        The chain; its model is copied, so the arm's own kinematics stay as they were.
    gravity_m_s2 : 3 floats
        Gravity in the base link's frame, m/s².
    payload_kg : float
        A point mass added to the body of the chain's last joint, at ``payload_com_mm`` in the tip
        link's frame (mm).

    Raises
    ------
    InputError
        A link moved by a joint of the chain has no mass (its URDF has no ``<inertial>``): torques would
        be meaningless. The message names the link.

    Examples
    --------
    >>> import numpy as np
    >>> from alcpso.base import resources
    >>> from alcpso.models import robot
    >>> arm = robot.URDFArm(resources.data("robots", "ur5_inertial.urdf"), "base_link", "tool0")
    >>> dyn = ArmDynamics(arm)
    >>> np.round(dyn.torques(np.zeros(6), np.zeros(6), np.zeros(6)), 3)[:3]   # arm stretched out
    array([  0.   , -59.171, -15.684])
    """

    def __init__(self, arm, gravity_m_s2=(0.0, 0.0, -9.81), payload_kg: float = 0.0,
                 payload_com_mm=(0.0, 0.0, 0.0)):
        pin = arm._pin
        self._pin = pin
        self.joints = arm.joints
        self.joint_names = arm.joint_names
        model = pin.Model(arm.model)
        data = model.createData()
        x0 = pin.neutral(model)
        pin.forwardKinematics(model, data, x0)
        pin.updateFramePlacements(model, data)
        base = data.oMf[arm._base].rotation                  # base axes -> world axes
        model.gravity.linear = base @ np.asarray(gravity_m_s2, float)
        if payload_kg > 0:
            frame = model.frames[arm._tip]
            com = frame.placement.act(np.asarray(payload_com_mm, float) / 1000.0)
            model.inertias[frame.parentJoint] += pin.Inertia(float(payload_kg), com, np.zeros((3, 3)))
        for jid in arm._joint_ids:
            if not model.inertias[jid].mass > 0.0:
                raise InputError(f"[robot] urdf: link {self._child_link(model, jid)!r} (moved by joint "
                                 f"{model.names[jid]!r}) has no mass: its <inertial> is missing, so the "
                                 "model has no torques")
        self.model, self.data = model, data
        self.gravity_m_s2 = tuple(float(g) for g in gravity_m_s2)
        self._iv = np.asarray(arm._iv)
        iq, nq = np.asarray(arm._iq), np.asarray(arm._nq)
        self._iq, self._one = iq, nq == 1                   # a continuous joint has 2 (cos, sin)
        self._x0 = x0
        self._chain = list(arm._joint_ids)

    def __getstate__(self):
        """Pickled without the pinocchio module (a process pool's workers import it again)."""
        state = self.__dict__.copy()
        state["_pin"] = None
        for key in ("_torque_jacobian", "_rate_jacobian", "_rate_maps"):    # casadi Functions, made again
            state.pop(key, None)
        return state

    def __setstate__(self, state):
        import pinocchio

        self.__dict__.update(state, _pin=pinocchio)

    def _child_link(self, model, jid: int) -> str:
        bodies = [f.name for f in model.frames if f.type == self._pin.FrameType.BODY and f.parentJoint == jid]
        return bodies[0] if bodies else model.names[jid]

    def _inputs(self, q, qd, qdd):
        q, qd, qdd = (np.asarray(v, float) for v in (q, qd, qdd))
        q, qd, qdd = np.broadcast_arrays(q, qd, qdd)
        if q.shape[-1:] != (self.joints,):
            raise ValueError(f"expected joint values with last dimension {self.joints}, got shape {q.shape}")
        flat = [v.reshape(-1, self.joints) * DEG for v in (q, qd, qdd)]
        S, nv = flat[0].shape[0], self.model.nv
        X = np.tile(self._x0, (S, 1))
        one, iq = self._one, self._iq
        X[:, iq[one]] = flat[0][:, one]
        X[:, iq[~one]], X[:, iq[~one] + 1] = np.cos(flat[0][:, ~one]), np.sin(flat[0][:, ~one])
        V, A = np.zeros((S, nv)), np.zeros((S, nv))
        V[:, self._iv], A[:, self._iv] = flat[1], flat[2]
        return q.shape[:-1], X, V, A

    def torques(self, q, qd, qdd) -> np.ndarray:
        """τ (..., N) N m of joint values (..., N) in deg, deg/s and deg/s²; they broadcast."""
        shape, X, V, A = self._inputs(q, qd, qdd)
        rnea, model, data = self._pin.rnea, self.model, self.data
        tau = np.array([rnea(model, data, x, v, a) for x, v, a in zip(X, V, A)])   # one C++ call per sample
        return tau[:, self._iv].reshape(shape + (self.joints,))

    def derivatives(self, q, qd, qdd):
        """τ and its derivatives dτ/dq, dτ/dq̇, dτ/dq̈ (..., N, N), in N m per degree (per deg/s, deg/s²)."""
        shape, X, V, A = self._inputs(q, qd, qdd)
        pin, model, data = self._pin, self.model, self.data
        S, iv, N = X.shape[0], self._iv, self.joints
        tau = np.empty((S, model.nv))
        out = np.empty((3, S, model.nv, model.nv))
        for k in range(S):                          # one C++ call per sample
            tau[k] = pin.rnea(model, data, X[k], V[k], A[k])
            out[0, k], out[1, k], out[2, k] = pin.computeRNEADerivatives(model, data, X[k], V[k], A[k])
        if model.nv != N or not np.array_equal(iv, np.arange(N)):
            tau, out = tau[:, iv], out[:, :, iv][..., iv]
        # Pinocchio fills the upper triangle of the mass matrix only.
        out[2] = np.triu(out[2]) + np.swapaxes(np.triu(out[2], 1), -1, -2)
        out *= DEG
        return (tau.reshape(shape + (N,)),) + tuple(d.reshape(shape + (N, N)) for d in out)

    def symbolic(self):
        """τ(y) as a casadi Function of y = (q, q̇, q̈) (3N, degrees): RNEA written out in casadi's SX, so
        that its exact first and second derivatives come from casadi (Pinocchio's Python bindings give
        no second derivatives). The chain's joints move; every other joint stays at its neutral value.

        Raises
        ------
        ValueError
            A joint of the chain is neither revolute nor prismatic.
        """
        import casadi as ca

        pin, model, N = self._pin, self.model, self.joints
        data = model.createData()
        pin.forwardKinematics(model, data, self._x0)
        y = ca.SX.sym("y", 3 * N)
        q, qd, qdd = (y[k * N:(k + 1) * N] * DEG for k in range(3))
        zero = ca.SX.zeros(3, 1)
        vel, acc = {0: (zero, zero)}, {0: (-ca.DM(model.gravity.linear), zero)}
        frames, force, axes = {}, {}, {}
        for i in range(1, model.njoints):
            placement = model.jointPlacements[i]
            R, p = ca.DM(placement.rotation), ca.DM(placement.translation)
            S = np.zeros(6)
            if i in self._chain:
                k = self._chain.index(i)
                S = np.asarray(data.joints[i].S, float).ravel()
                lin, ang = S[:3], S[3:]
                if np.linalg.norm(ang) > 0 and np.linalg.norm(lin) == 0:
                    w = ca.DM(ang)
                    W = ca.skew(w)
                    R = ca.mtimes(R, ca.DM.eye(3) + ca.sin(q[k]) * W + (1 - ca.cos(q[k])) * ca.mtimes(W, W))
                elif np.linalg.norm(lin) > 0 and np.linalg.norm(ang) == 0:
                    p = p + ca.mtimes(R, ca.DM(lin)) * q[k]
                else:
                    raise ValueError(f"joint {model.names[i]!r} is neither revolute nor prismatic")
                sd, sdd = ca.DM(S) * qd[k], ca.DM(S) * qdd[k]
            else:
                sd = sdd = ca.SX.zeros(6, 1)
            frames[i], axes[i] = (R, p), S
            pv, pw = vel[model.parents[i]]
            pa, pal = acc[model.parents[i]]
            Rt = R.T
            v = ca.mtimes(Rt, pv - ca.cross(p, pw)) + sd[:3]
            w = ca.mtimes(Rt, pw) + sd[3:]
            a = ca.mtimes(Rt, pa - ca.cross(p, pal)) + sdd[:3] + ca.cross(w, sd[:3]) + ca.cross(v, sd[3:])
            al = ca.mtimes(Rt, pal) + sdd[3:] + ca.cross(w, sd[3:])
            vel[i], acc[i] = (v, w), (a, al)
            inertia = model.inertias[i]
            hf, hn = _inertia_times(inertia, v, w)
            ff, fn = _inertia_times(inertia, a, al)
            force[i] = [ff + ca.cross(w, hf), fn + ca.cross(w, hn) + ca.cross(v, hf)]
        tau = [None] * N
        for i in range(model.njoints - 1, 0, -1):
            f, n = force[i]
            if i in self._chain:
                S = axes[i]
                tau[self._chain.index(i)] = ca.dot(ca.DM(S[:3]), f) + ca.dot(ca.DM(S[3:]), n)
            parent = model.parents[i]
            if parent > 0:
                R, p = frames[i]
                fp = ca.mtimes(R, f)
                force[parent][0] += fp
                force[parent][1] += ca.mtimes(R, n) + ca.cross(p, fp)
        return ca.Function("tau", [y], [ca.vertcat(*tau)])

    def static(self, q) -> np.ndarray:
        """The torques that hold configurations q (..., N), deg, still against gravity: N m."""
        q = np.asarray(q, float)
        return self.torques(q, np.zeros_like(q), np.zeros_like(q))


def _inertia_times(inertia, lin, ang):
    """A spatial inertia (mass, centre of mass c, rotational inertia about c) times a motion: a force."""
    import casadi as ca

    c = ca.DM(inertia.lever)
    f = float(inertia.mass) * (lin - ca.cross(c, ang))
    return f, ca.mtimes(ca.DM(inertia.inertia), ang) + ca.cross(c, f)


def from_environment(robot, arm=None) -> ArmDynamics:
    """The dynamics of an environment's ``[robot]`` (a URDF arm with inertias).

    Parameters
    ----------
    robot : alcpso.schema.Robot
        The section; ``model`` must be ``"urdf"``.
    arm : URDFArm, optional
        The arm already built from it.

    Returns
    -------
    ArmDynamics
    """
    from .urdf_arm import URDFArm

    if robot is None or robot.model != "urdf":
        what = "a joint-space task" if robot is None else f"a {robot.model} arm"
        raise InputError(f"torques need a [robot] with inertias (model = \"urdf\"); {what} has none")
    if arm is not None:
        return ArmDynamics(arm, robot.gravity_m_s2, robot.payload_kg, robot.payload_com_mm)
    try:
        stat = os.stat(robot.urdf)
        key = (robot, stat.st_mtime_ns, stat.st_size)
    except (OSError, TypeError):
        key = None
    known = _MADE.get(key) if key is not None else None
    if known is None:
        known = ArmDynamics(URDFArm.from_environment(robot), robot.gravity_m_s2, robot.payload_kg,
                            robot.payload_com_mm)
        if key is not None:
            _MADE.clear()                   # the last arm only: a study or a refinement asks for it again
            _MADE[key] = known
    return known


# The dynamics last made from a [robot] section (and its URDF file's state): each round of a path
# tolerance builds its problem again, and with the same object its compiled torque function is reused.
_MADE: dict = {}


def maybe(robot, known=None):
    """The dynamics of ``robot`` when it has them (a URDF arm whose chain has masses), else None.

    ``known``, when given (a problem's own dynamics), is returned as it is. What the outputs use to add
    torques where there are any, without asking which kind of arm they hold.
    """
    if known is not None:
        return known
    if robot is None or robot.model != "urdf":
        return None
    try:
        return from_environment(robot)
    except InputError:
        return None


def along(dynamics, samples) -> np.ndarray:
    """τ (samples, N) N m of a sampled trajectory (``Trajectory.sample``'s dict, degrees)."""
    return dynamics.torques(samples["position"], samples["velocity"], samples["acceleration"])
