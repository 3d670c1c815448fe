"""A planned trajectory executed in MuJoCo: the physics check of the torques and of the paper's claim that
less jerk means less vibration.

The arm is MuJoCo's own reading of the task's URDF (its ``<visual>`` and ``<collision>`` elements dropped:
MuJoCo cannot read the meshes, and contacts play no part), with the timestep 1 ms, no joint damping or
armature, gravity from ``[robot] gravity_m_s2`` and the payload as a point mass in its own body at
``payload_com_mm`` of the tip link. A PD controller plus feed-forward runs at 1 kHz: τ = τ_ff(t) +
Kp (q_d − q) + Kd (q̇_d − q̇), the feed-forward our planned RNEA torque (``"rnea"``) or MuJoCo's inverse
dynamics of the desired motion on the rigid model (``"mujoco"``, ``mj_inverse``).

The flexible element: the payload on three slide joints along the tip link's axes, each a spring of
natural frequency ``frequency_hz`` and damping ratio ``damping_ratio`` for the payload's mass. It starts
at its static equilibrium; the residual vibration is its deflection about the equilibrium of the final
pose over ``window_s`` after the motion ends. ``mujoco`` (the extra ``sim``) is imported inside the
functions that use it.
"""

from __future__ import annotations

import contextlib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base.errors import InputError
from ..base.progress import reporter

EXTRA = "sim"
TIMESTEP_S = 1e-3
MAX_URDF_BYTES = 16 << 20
FEED_FORWARDS = ("rnea", "mujoco")
DEG = np.pi / 180.0


def _mujoco():
    try:
        import mujoco
    except ImportError:
        raise InputError(f"mujoco is not installed: it comes with the optional extra '{EXTRA}' "
                         f"(pip install \"alcpso[{EXTRA}]\")") from None
    return mujoco


def urdf_for_mujoco(path) -> str:
    """The URDF's text without visuals and collisions, with a ``<mujoco>`` block that keeps every link
    (``fusestatic="false"``, so the tip link stays a body to hang the payload on)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"[robot] urdf: {path} is not a file")
    if path.stat().st_size > MAX_URDF_BYTES:
        raise InputError(f"[robot] urdf: {path} is larger than {MAX_URDF_BYTES >> 20} MiB")
    try:
        root = ET.fromstring(path.read_bytes())
    except ET.ParseError as e:
        raise InputError(f"[robot] urdf: {path} is not XML: {e}") from None
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for e in link.findall(tag):
                link.remove(e)
    for e in root.findall("mujoco"):
        root.remove(e)
    block = ET.SubElement(root, "mujoco")
    ET.SubElement(block, "compiler", discardvisual="true", fusestatic="false", angle="radian")
    return ET.tostring(root, encoding="unicode")


@dataclass(frozen=True)
class Flexible:
    """The payload on a spring-damper in each axis of the tip link's frame."""

    frequency_hz: float = 4.0
    damping_ratio: float = 0.02

    def __post_init__(self):
        for name in ("frequency_hz", "damping_ratio"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"{name} must be positive and finite, got {v!r}")


def physics_task(env, fallback: str | None = None):
    """The task the physics check runs: ``env`` when MuJoCo can run its arm, else the shipped task
    ``fallback`` (a URDF arm with inertias, so that the check runs on any task), else None; and a line
    saying why ``env``'s arm was not run (None when it was).

    Examples
    --------
    >>> import alcpso
    >>> task, why = physics_task(alcpso.load(), "ur5_torque")     # the paper's planar arm has no inertias
    >>> task.robot.model, why.split(": ")[1]
    ('urdf', 'no physics check')
    """
    def why_not(e):
        try:
            build(e.robot)
        except InputError as error:
            return f"{e.source}: no physics check: {error}"
        return None

    why = why_not(env)
    if why is None:
        return env, None
    if fallback is not None:
        from ..task import problems

        shipped = problems.task(fallback)
        if why_not(shipped) is None:
            return shipped, f"{why}; the shipped task {fallback} (data/problems/{fallback}.toml) runs instead"
    return None, why


def build(robot, flexible: Flexible | None = None):
    """The MuJoCo model of an environment's ``[robot]`` (a URDF arm with inertias) and its payload.

    Returns ``(model, joints)``: an ``mujoco.MjModel`` and, per joint of our chain in its order, the
    ``(qpos address, dof address)`` of the MuJoCo joint of the same name.

    Raises
    ------
    InputError
        Not a URDF arm, or a link of the chain without mass (the message names it): the same check as
        :func:`alcpso.models.dynamics.from_environment`.
    """
    from ..models.dynamics import from_environment

    dyn = from_environment(robot)                 # the one check of inertias; names the link
    mujoco = _mujoco()
    spec = mujoco.MjSpec.from_string(urdf_for_mujoco(robot.urdf))
    tip = spec.body(robot.tip_link)
    if tip is None:
        raise InputError(f"[robot] tip_link {robot.tip_link!r}: MuJoCo's reading of the URDF has no such body")
    mass = float(robot.payload_kg)
    if flexible is not None and not mass > 0:
        raise InputError("[robot] payload_kg: the flexible element is the payload on a spring, it needs a mass > 0")
    if mass > 0:
        body = tip.add_body(name="payload", pos=np.asarray(robot.payload_com_mm, float) / 1000.0)
        body.explicitinertial = True
        body.ipos, body.iquat = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])   # its centre of mass at its origin
        body.mass, body.inertia = mass, np.full(3, 1e-9)    # a point mass, as in alcpso.models.dynamics
        if flexible is not None:
            w = 2.0 * np.pi * flexible.frequency_hz
            for k, axis in enumerate(np.eye(3)):
                body.add_joint(name=f"payload_{'xyz'[k]}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis,
                               stiffness=[mass * w * w], damping=2.0 * flexible.damping_ratio * mass * w)
    spec.option.timestep = TIMESTEP_S
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    base = data.body(robot.base_link).xmat.reshape(3, 3)   # base axes -> world axes
    model.opt.gravity[:] = base @ np.asarray(robot.gravity_m_s2, float)
    model.dof_damping[:] = 0.0
    model.dof_armature[:] = 0.0
    joints = []
    for name in dyn.joint_names:
        j = model.joint(name)
        if j.type[0] != mujoco.mjtJoint.mjJNT_HINGE:
            raise InputError(f"[robot] urdf: joint {name!r} is not revolute in MuJoCo's reading")
        joints.append((int(j.qposadr[0]), int(j.dofadr[0])))
    return model, np.array(joints), dyn


@dataclass(frozen=True)
class Run:
    """What one simulated execution measured; angles in degrees, torques N m, deflections mm."""

    times: np.ndarray           # (S,) s
    desired: np.ndarray         # (S, N) deg
    actual: np.ndarray          # (S, N) deg
    applied: np.ndarray         # (S, N) N m, what the controller applied at each step
    planned: np.ndarray         # (S, N) N m, RNEA of the desired motion (the plan's torques)
    duration: float             # s, the trajectory's end
    deflection: np.ndarray | None = None   # (S, 3) mm, the payload about its equilibrium (flexible only)

    @property
    def error_deg(self) -> np.ndarray:
        return self.actual - self.desired

    def tracking(self) -> dict[str, np.ndarray]:
        """Max |error| and RMS error per joint (deg) while the trajectory runs."""
        e = self.error_deg[self.times <= self.duration + 1e-12]
        return {"max": np.abs(e).max(axis=0), "rms": np.sqrt((e * e).mean(axis=0))}

    def torque_gap(self) -> dict[str, np.ndarray]:
        """Applied minus planned torques while the trajectory runs: max |gap| and RMS per joint (N m)."""
        d = (self.applied - self.planned)[self.times <= self.duration + 1e-12]
        return {"max": np.abs(d).max(axis=0), "rms": np.sqrt((d * d).mean(axis=0))}

    def residual_mm(self, window_s: float = 2.0) -> float:
        """RMS of the payload's deflection (norm over the three axes) about its final equilibrium over
        ``window_s`` after the motion ends."""
        if self.deflection is None:
            raise InputError("residual vibration needs the flexible payload (simulate with flexible=...)")
        after = (self.times > self.duration) & (self.times <= self.duration + window_s + 1e-12)
        d = self.deflection[after]
        return float(np.sqrt((d * d).sum(axis=1).mean()))


def _equilibrium(model, data, flexible: Flexible) -> np.ndarray:
    """The slide joints' static deflection (m) in the payload's current orientation: k d = m Rᵀ g, k = m ω²."""
    w = 2.0 * np.pi * flexible.frequency_hz
    R = data.body("payload").xmat.reshape(3, 3)
    return R.T @ model.opt.gravity / (w * w)


def simulate(trajectory, robot, feed_forward: str = "rnea", bandwidth_hz: float = 10.0,
             flexible: Flexible | None = None, settle_s: float = 2.0) -> Run:
    """Execute ``trajectory`` (degrees, a :class:`alcpso.models.trajectory.Trajectory` or any sampleable like
    it) on the MuJoCo model of ``robot`` at 1 kHz, then hold its last point for ``settle_s``.

    Parameters
    ----------
    trajectory : Trajectory
        What to run, q(t) in degrees.
    robot : alcpso.schema.Robot
        A URDF arm with inertias (the environment's ``[robot]``).
    feed_forward : {"rnea", "mujoco"}
        Our planned RNEA torque of the desired motion, or MuJoCo's ``mj_inverse`` of it on the rigid model.
    bandwidth_hz : float
        The PD loop: Kp = M_jj ω², Kd = 2 M_jj ω, ω = 2π ``bandwidth_hz``, M_jj the mass matrix's diagonal
        at the start (a critically damped loop per joint).
    flexible : Flexible, optional
        The payload on springs; without, the payload is rigid.
    settle_s : float
        How long the last point is held after the motion.

    Returns
    -------
    Run
        Deterministic: the same inputs give the same bits (no random choice anywhere).
    """
    mujoco = _mujoco()
    if feed_forward not in FEED_FORWARDS:
        raise InputError(f"feed_forward must be one of {', '.join(FEED_FORWARDS)}, got {feed_forward!r}")
    for name, v in (("bandwidth_hz", bandwidth_hz), ("settle_s", settle_s)):
        if not (np.isfinite(v) and v >= 0) or (name == "bandwidth_hz" and v == 0):
            raise InputError(f"{name} must be {'positive' if name == 'bandwidth_hz' else '>= 0'} and finite, "
                             f"got {v!r}")
    model, joints, dyn = build(robot, flexible)
    qa, da = joints[:, 0], joints[:, 1]
    T = float(trajectory.duration)
    steps = int(np.floor((T + settle_s) / TIMESTEP_S + 1e-9)) + 1
    if steps > 10_000_000:
        raise InputError(f"duration {T:g} s + settle_s {settle_s:g} s is more than 10^7 steps of 1 ms")
    t = np.arange(steps) * TIMESTEP_S
    moving = (t <= T)[:, None]
    qd = trajectory(t, 0) * DEG
    vd, ad = (np.where(moving, trajectory(t, k), 0.0) * DEG for k in (1, 2))
    planned = dyn.torques(qd / DEG, vd / DEG, ad / DEG)
    if feed_forward == "mujoco":
        rigid, rj, _ = build(robot, None)
        ff = _inverse(mujoco, rigid, rj, qd, vd, ad)
    else:
        ff = planned
    data = mujoco.MjData(model)
    data.qpos[qa] = qd[0]
    mujoco.mj_forward(model, data)
    zero = np.zeros(dyn.joints)
    m = np.diag(dyn.derivatives(qd[0] / DEG, zero, zero)[3]) / DEG      # M_jj, kg m² (per rad/s²)
    w = 2.0 * np.pi * bandwidth_hz
    kp, kd = m * w * w, 2.0 * m * w
    slides = None
    if flexible is not None:
        slides = np.array([model.joint(f"payload_{c}").qposadr[0] for c in "xyz"])
        data.qpos[slides] = _equilibrium(model, data, flexible)
        mujoco.mj_forward(model, data)
    actual, applied = np.empty_like(qd), np.empty_like(qd)
    deflection = np.empty((steps, 3)) if flexible is not None else None
    with _warnings_kept(mujoco) as said:
        for k in range(steps):                      # the simulator steps in time: one C call per step
            q, v = data.qpos[qa], data.qvel[da]
            actual[k] = q
            tau = ff[k] + kp * (qd[k] - q) + kd * (vd[k] - v)
            applied[k] = tau
            if flexible is not None:
                deflection[k] = data.qpos[slides] - _equilibrium(model, data, flexible)
            data.qfrc_applied[da] = tau
            mujoco.mj_step(model, data)
            if said or any(data.warning[int(getattr(mujoco.mjtWarning, w))].number for w in _BAD):
                raise InputError(f"MuJoCo's simulation became unstable at t = {t[k]:.3g} s (step "
                                 f"{TIMESTEP_S * 1e3:g} ms, PD bandwidth {bandwidth_hz:g} Hz): "
                                 f"{said[0] if said else 'a position, velocity or acceleration was not finite'}"
                                 "; its numbers would be garbage (check the URDF's inertias, or lower "
                                 "bandwidth_hz)")
    return Run(t, qd / DEG, actual / DEG, applied, planned, T,
               None if deflection is None else deflection * 1000.0)


_BAD = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC")


@contextlib.contextmanager
def _warnings_kept(mujoco):
    """MuJoCo's warnings as a list: by default it prints them and appends them to ``MUJOCO_LOG.TXT`` in
    the working folder (a notebook's folder, not the run's ``--out``); here they stop the run instead."""
    said: list[str] = []
    before = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda text: said.append(" ".join(str(text).split())))
    try:
        yield said
    finally:
        mujoco.set_mju_user_warning(before)


def _inverse(mujoco, model, joints, q, v, a) -> np.ndarray:
    """MuJoCo's inverse dynamics (``mj_inverse``) of the desired motion on the rigid model, N m."""
    data = mujoco.MjData(model)
    qa, da = joints[:, 0], joints[:, 1]
    out = np.empty_like(q)
    for k in range(len(q)):                         # one C call per sample
        data.qpos[qa], data.qvel[da], data.qacc[da] = q[k], v[k], a[k]
        mujoco.mj_inverse(model, data)
        out[k] = data.qfrc_inverse[da]
    return out


def inverse_gap(trajectory, robot, rate_hz: float = 1000.0) -> np.ndarray:
    """Max |MuJoCo's mj_inverse − our RNEA| per joint (N m) over the desired motion sampled at ``rate_hz``:
    two independent inverse dynamics of the same model (MuJoCo's reading of the URDF, Pinocchio's)."""
    mujoco = _mujoco()
    model, joints, dyn = build(robot, None)
    _, s = trajectory.sample(rate_hz)
    q, v, a = (s[k] for k in ("position", "velocity", "acceleration"))
    ours = dyn.torques(q, v, a)
    return np.abs(_inverse(mujoco, model, joints, q * DEG, v * DEG, a * DEG) - ours).max(axis=0)


def vibration(env, k_ts, method: str | None = "recommended", seed: int | None = None, feed_forward: str = "rnea",
              bandwidth_hz: float = 10.0, flexible: Flexible | None = None, window_s: float = 2.0,
              progress=None) -> tuple[dict, list[dict]]:
    """Each weighting solved and run with the payload on springs, then held for ``window_s``: the residual
    vibration that the jerk term is there to reduce, measured rather than argued.

    Parameters
    ----------
    env : alcpso.schema.Environment
        A URDF arm with inertias and a payload (``[robot] payload_kg`` > 0).
    k_ts : iterable of float
        The weightings K_T, each solved by ``method`` (as ``alcpso.solvers.solve``, with ``seed``).
    feed_forward, bandwidth_hz
        As :func:`simulate`.
    flexible : Flexible, optional
        The payload's springs (default: ``Flexible()``).
    window_s : float
        The residual vibration is measured over this long after the motion ends.
    progress : callable(str), optional
        Told ``vibration [i/total] ...`` after every run (default: this module's logger).

    Returns
    -------
    (dict, list of dict)
        K_T -> :class:`Run`, and one row per K_T (its K_T, total time, jerk integral, feasibility, the peak
        deflection during the motion, the residual RMS after it, the worst tracking error), in order;
        ``alcpso.report.dynamics.vibration_table`` makes the table of them.
    """
    from ..solvers import solve
    from ..task.problem import TimeJerkProblem

    say = reporter(progress, __name__)
    flexible = Flexible() if flexible is None else flexible
    k_ts = list(k_ts)
    runs, rows = {}, []
    for i, kt in enumerate(k_ts, 1):
        problem = TimeJerkProblem.from_environment(env, k_t=kt)
        result = solve(problem, method, env, seed=seed)
        trajectory = problem.trajectory(result.h)
        run = simulate(trajectory, env.robot, feed_forward, bandwidth_hz, flexible, settle_s=window_s)
        moving = run.times <= run.duration
        runs[kt] = run
        rows.append({"K_T": kt, "total time (s)": trajectory.duration, "jerk integral": result.jerk_integral,
                     "feasible": result.feasible,
                     "peak deflection (mm)": float(np.linalg.norm(run.deflection[moving], axis=1).max()),
                     "residual rms (mm)": run.residual_mm(window_s),
                     "max tracking error (deg)": float(run.tracking()["max"].max())})
        say(f"vibration [{i}/{len(k_ts)}] K_T = {kt:g}: {trajectory.duration:.4g} s, residual "
            f"{rows[-1]['residual rms (mm)']:.3g} mm")
    return runs, rows
