<?xml version="1.0"?>
<!-- UR5, kinematics only (no inertias, no meshes): Universal Robots' published standard
     Denavit-Hartenberg parameters of the UR5 (d1 = 89.159, a2 = -425, a3 = -392.25, d4 = 109.15,
     d5 = 94.65, d6 = 82.3 mm; alpha1 = alpha4 = pi/2, alpha5 = -pi/2), written as a URDF: link i is
     DH frame i, joint i turns about z of frame i-1, and each joint origin holds the previous row's
     fixed part Tz(d) Tx(a) Rx(alpha) (xyz = "a 0 d", rpy = "alpha 0 0"). Generated for alcpso.
     The visuals are cylinders of about the UR5's sizes (joint housings, upper arm, forearm,
     flange), for the recordings only; the kinematics do not read them. -->
<robot name="ur5">
  <material name="ur_blue"><color rgba="0.38 0.6 0.8 1"/></material>
  <material name="ur_grey"><color rgba="0.78 0.79 0.8 1"/></material>
  <material name="ur_dark"><color rgba="0.3 0.3 0.32 1"/></material>
  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.06"/></geometry>
      <material name="ur_dark"/>
    </visual>
  </link>
  <link name="shoulder_pan_link">
    <visual>
      <origin xyz="0 0 0.0445" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.089"/></geometry>
      <material name="ur_blue"/>
    </visual>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_pan_link"/>
    <origin xyz="0.0 0 0.0" rpy="0.0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
  </joint>
  <link name="shoulder_lift_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.135"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <visual>
      <origin xyz="-0.2125 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.045" length="0.425"/></geometry>
      <material name="ur_grey"/>
    </visual>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_pan_link"/>
    <child link="shoulder_lift_link"/>
    <origin xyz="0.0 0 0.089159" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
  </joint>
  <link name="elbow_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.12"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <visual>
      <origin xyz="-0.196125 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.038" length="0.39225"/></geometry>
      <material name="ur_grey"/>
    </visual>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="shoulder_lift_link"/>
    <child link="elbow_link"/>
    <origin xyz="-0.425 0 0.0" rpy="0.0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
  </joint>
  <link name="wrist_1_link">
    <visual>
      <origin xyz="0 0 0.032075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.15415"/></geometry>
      <material name="ur_blue"/>
    </visual>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="elbow_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.39225 0 0.0" rpy="0.0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
  </joint>
  <link name="wrist_2_link">
    <visual>
      <origin xyz="0 0 0.024825" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.13965"/></geometry>
      <material name="ur_blue"/>
    </visual>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0.0 0 0.10915" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
  </joint>
  <link name="wrist_3_link">
    <visual>
      <origin xyz="0 0 0.0075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.105"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.07115" rpy="0 0 0"/>
      <geometry><cylinder radius="0.032" length="0.0223"/></geometry>
      <material name="ur_grey"/>
    </visual>
  </link>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0.0 0 0.09465" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
  </joint>
  <link name="tool0"/>
  <joint name="tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0.0 0 0.0823" rpy="0.0 0 0"/>
  </joint>
</robot>
