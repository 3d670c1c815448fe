"""Joint torques against a closed-form 2-link planar arm (written here, not Pinocchio's), the payload,
gravity, and the bad inputs of the dynamics keys."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from alcpso.base import resources
from alcpso.base.errors import InputError
from alcpso.models import dynamics, robot

L1, L2, R1, R2, M1, M2, I1, I2 = 0.7, 0.5, 0.3, 0.2, 3.0, 2.0, 0.05, 0.02
G = 9.81

URDF = f"""<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  <link name="link1"><inertial><origin xyz="{R1} 0 0"/><mass value="{M1}"/>
    <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="{I1}"/></inertial></link>
  <link name="link2"><inertial><origin xyz="{R2} 0 0"/><mass value="{M2}"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="{I2}"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/><origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-6" upper="6" effort="100" velocity="3"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="{L1} 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-6" upper="6" effort="100" velocity="3"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/><origin xyz="{L2} 0 0"/></joint>
</robot>
"""


def closed_form(q, qd, qdd, m2=M2, r2=R2, i2=I2):
    """Textbook 2-link arm in the vertical x-y plane, gravity along -y: M(q) q'' + C(q, q') q' + g(q)."""
    q1, q2 = q[..., 0], q[..., 1]
    d1, d2 = qd[..., 0], qd[..., 1]
    a1, a2 = qdd[..., 0], qdd[..., 1]
    c2, s2 = np.cos(q2), np.sin(q2)
    m11 = I1 + i2 + M1 * R1**2 + m2 * (L1**2 + r2**2 + 2 * L1 * r2 * c2)
    m12 = i2 + m2 * (r2**2 + L1 * r2 * c2)
    m22 = i2 + m2 * r2**2
    h = m2 * L1 * r2 * s2
    g1 = (M1 * R1 + m2 * L1) * G * np.cos(q1) + m2 * r2 * G * np.cos(q1 + q2)
    g2 = m2 * r2 * G * np.cos(q1 + q2)
    t1 = m11 * a1 + m12 * a2 - h * (2 * d1 * d2 + d2**2) + g1
    t2 = m12 * a1 + m22 * a2 + h * d1**2 + g2
    return np.stack([t1, t2], axis=-1)


@pytest.fixture
def arm(tmp_path):
    path = tmp_path / "two_link.urdf"
    path.write_text(URDF)
    return robot.URDFArm(path, "base", "tip")


def samples(seed=1, count=50):
    rng = np.random.default_rng(seed)
    return rng.uniform(-180, 180, (count, 2)), rng.normal(0, 90, (count, 2)), rng.normal(0, 200, (count, 2))


def test_torques_equal_the_closed_form(arm):
    dyn = dynamics.ArmDynamics(arm, gravity_m_s2=(0.0, -G, 0.0))
    q, qd, qdd = samples()
    tau = dyn.torques(q, qd, qdd)
    want = closed_form(*(np.deg2rad(v) for v in (q, qd, qdd)))
    assert tau.shape == (50, 2)
    np.testing.assert_allclose(tau, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


def test_payload_is_a_point_mass_at_the_tip(arm):
    mp = 1.5
    dyn = dynamics.ArmDynamics(arm, gravity_m_s2=(0.0, -G, 0.0), payload_kg=mp, payload_com_mm=(0.0, 0.0, 0.0))
    q, qd, qdd = samples(2)
    m2 = M2 + mp
    r2 = (M2 * R2 + mp * L2) / m2                       # the combined body's centre of mass
    i2 = I2 + M2 * (R2 - r2) ** 2 + mp * (L2 - r2) ** 2  # about it (parallel axes)
    want = closed_form(*(np.deg2rad(v) for v in (q, qd, qdd)), m2=m2, r2=r2, i2=i2)
    np.testing.assert_allclose(dyn.torques(q, qd, qdd), want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


def test_gravity_along_the_joint_axes_holds_nothing(arm):
    dyn = dynamics.ArmDynamics(arm, gravity_m_s2=(0.0, 0.0, -G))
    q = samples(3)[0]
    assert np.abs(dyn.static(q)).max() < 1e-12


def test_derivatives_match_finite_differences(arm):
    dyn = dynamics.ArmDynamics(arm, gravity_m_s2=(0.0, -G, 0.0), payload_kg=0.5)
    q, qd, qdd = (v[0] for v in samples(4, 1))
    tau, dq, dv, da = dyn.derivatives(q, qd, qdd)
    eps = 1e-5
    for k, d in enumerate((dq, dv, da)):
        for j in range(2):
            lo, hi = [q.copy(), qd.copy(), qdd.copy()], [q.copy(), qd.copy(), qdd.copy()]
            lo[k][j] -= eps
            hi[k][j] += eps
            fd = (dyn.torques(*hi) - dyn.torques(*lo)) / (2 * eps)
            np.testing.assert_allclose(d[:, j], fd, rtol=1e-6, atol=1e-8)


def test_a_model_without_inertias_names_the_link():
    arm = robot.URDFArm(resources.data("robots", "ur5.urdf"), "base_link", "tool0")
    with pytest.raises(InputError, match="shoulder_pan_link"):
        dynamics.ArmDynamics(arm)


def test_ur5_inertial_matches_the_kinematic_ur5():
    """The inertial UR5 (upstream frames) and the DH one reach the same tip for the same angles, up to
    upstream's base rotation and tool frame: their joint-to-tip distances agree."""
    a = robot.URDFArm(resources.data("robots", "ur5_inertial.urdf"), "base_link", "tool0")
    b = robot.URDFArm(resources.data("robots", "ur5.urdf"), "base_link", "tool0")
    q = np.deg2rad(samples(5, 20)[0].repeat(3, axis=1))
    ra, rb = np.linalg.norm(a.forward(q), axis=-1), np.linalg.norm(b.forward(q), axis=-1)
    np.testing.assert_allclose(ra, rb, atol=1e-6)
