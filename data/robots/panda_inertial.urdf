<?xml version="1.0"?>
<!-- Franka Emika Panda arm with inertias, panda_link0 (base) to panda_link8 (flange).
     Source: https://github.com/Gepetto/example-robot-data, file
     robots/panda_description/urdf/panda.urdf at commit 39aa94379908fa743da90b21dc9e1fb8308f746b
     (2025-04-23; the file last changed in 17d69f9bca7d4f78fa9b7a7e4c93f62d6c093472), itself generated
     by xacro from franka_ros (Franka Emika GmbH, https://github.com/frankaemika/franka_ros,
     franka_description/robots/panda/panda.urdf.xacro), whose inertials example-robot-data merged in
     from franka_description's Gazebo URDF (commit 7be9734c85f9cbe909ff6c0f49a70fd1989b38a4).
     Licence: Apache License 2.0 (robots/panda_description/LICENSE and README.md of example-robot-data:
     "upstream: franka_ros ... license: Apache 2.0"; the rest of example-robot-data is BSD-3-Clause),
     copyright of the original authors (Franka Emika GmbH and the franka_ros contributors;
     example-robot-data: LAAS-CNRS, University of Edinburgh, INRIA). Full text:
     https://www.apache.org/licenses/LICENSE-2.0 (a copy beside this file: LICENSE-panda)
     Changed here (a modified file, Apache-2.0 section 4(b)):
     - kept links panda_link0..panda_link8 and joints panda_joint1..7 and the fixed panda_joint8; removed
       the hand (panda_hand_joint, panda_hand, panda_hand_tcp and its joint, both fingers and their
       prismatic joints, one of them a <mimic>);
     - every <visual> and <collision> mesh (package://...) replaced by one cylinder per link, in the link
       frame, joining the link's origin to its child joint's origin (radius 0.06 m, 0.05 m and 0.045 m at
       the wrist; a 0.12 m joint housing where the offset is zero, panda_link5; 0.14 m and 0.193 m for
       the base column split at z = 0.14 m between panda_link0 and panda_link1); panda_link8 has none;
     - removed each joint's <safety_controller> (its soft limits equal the hard ones) and its Gazebo
       <dynamics> (damping 0.003, viscous friction): the planner models no friction;
     - re-indented. Every <inertial> block (masses, centres of mass, inertia tensors, in the link
       frames), every joint <origin> and <axis>, and every <limit> (position, velocity rad/s, effort
       N m) are upstream's, unchanged. panda_link8 keeps upstream's zero mass. -->
<robot name="panda">
  <link name="panda_link0">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.07"/>
      <geometry>
        <cylinder radius="0.06" length="0.14"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.07"/>
      <geometry>
        <cylinder radius="0.06" length="0.14"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="-0.041018 -0.00014 0.049974"/>
      <mass value="0.629769"/>
      <inertia ixx="0.00315" ixy="8.2904e-07" ixz="0.00015" iyy="0.00388" iyz="8.2299e-06" izz="0.004285"/>
    </inertial>
  </link>
  <link name="panda_link1">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 -0.0965"/>
      <geometry>
        <cylinder radius="0.06" length="0.193"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 -0.0965"/>
      <geometry>
        <cylinder radius="0.06" length="0.193"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.003875 0.002081 -0.04762"/>
      <mass value="4.970684"/>
      <inertia ixx="0.70337" ixy="-0.000139" ixz="0.006772" iyy="0.70661" iyz="0.019169" izz="0.009117"/>
    </inertial>
  </link>
  <joint name="panda_joint1" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 0.333"/>
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <axis xyz="0 0 1"/>
    <limit effort="87.0" lower="-2.8973" upper="2.8973" velocity="2.175"/>
  </joint>
  <link name="panda_link2">
    <visual>
      <origin rpy="1.5707963267948966 0 0" xyz="0 -0.158 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.316"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="1.5707963267948966 0 0" xyz="0 -0.158 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.316"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="-0.003141 -0.02872  0.003495"/>
      <mass value="0.646926"/>
      <inertia ixx="0.007962" ixy="-0.003925" ixz="0.010254" iyy="0.02811" iyz="0.000704" izz="0.025995"/>
    </inertial>
  </link>
  <joint name="panda_joint2" type="revolute">
    <origin rpy="-1.5707963267948966 0 0" xyz="0 0 0"/>
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <axis xyz="0 0 1"/>
    <limit effort="87.0" lower="-1.7628" upper="1.7628" velocity="2.175"/>
  </joint>
  <link name="panda_link3">
    <visual>
      <origin rpy="0 1.5707963267948966 0" xyz="0.04125 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.0825"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="0 1.5707963267948966 0" xyz="0.04125 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.0825"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="2.7518e-02 3.9252e-02 -6.6502e-02"/>
      <mass value="3.228604"/>
      <inertia ixx="0.037242" ixy="-0.004761" ixz="-0.011396" iyy="0.036155" iyz="-0.012805" izz="0.01083"/>
    </inertial>
  </link>
  <joint name="panda_joint3" type="revolute">
    <origin rpy="1.5707963267948966 0 0" xyz="0 -0.316 0"/>
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <axis xyz="0 0 1"/>
    <limit effort="87.0" lower="-2.8973" upper="2.8973" velocity="2.175"/>
  </joint>
  <link name="panda_link4">
    <visual>
      <origin rpy="-1.5707963267948966 0 0.2116268087656298" xyz="-0.04125 0.192 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.3928"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="-1.5707963267948966 0 0.2116268087656298" xyz="-0.04125 0.192 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.3928"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="-5.317e-02 1.04419e-01 2.7454e-02"/>
      <mass value="3.587895"/>
      <inertia ixx="0.025853" ixy="0.007796" ixz="-0.001332" iyy="0.019552" iyz="0.008641" izz="0.028323"/>
    </inertial>
  </link>
  <joint name="panda_joint4" type="revolute">
    <origin rpy="1.5707963267948966 0 0" xyz="0.0825 0 0"/>
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <axis xyz="0 0 1"/>
    <limit effort="87.0" lower="-3.0718" upper="-0.0698" velocity="2.175"/>
  </joint>
  <link name="panda_link5">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.12"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.12"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="-1.1953e-02 4.1065e-02 -3.8437e-02"/>
      <mass value="1.225946"/>
      <inertia ixx="0.035549" ixy="-0.002117" ixz="-0.004037" iyy="0.029474" iyz="0.000229" izz="0.008627"/>
    </inertial>
  </link>
  <joint name="panda_joint5" type="revolute">
    <origin rpy="-1.5707963267948966 0 0" xyz="-0.0825 0.384 0"/>
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <axis xyz="0 0 1"/>
    <limit effort="12.0" lower="-2.8973" upper="2.8973" velocity="2.61"/>
  </joint>
  <link name="panda_link6">
    <visual>
      <origin rpy="0 1.5707963267948966 0" xyz="0.044 0 0"/>
      <geometry>
        <cylinder radius="0.05" length="0.088"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="0 1.5707963267948966 0" xyz="0.044 0 0"/>
      <geometry>
        <cylinder radius="0.05" length="0.088"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="6.0149e-02 -1.4117e-02 -1.0517e-02"/>
      <mass value="1.666555"/>
      <inertia ixx="0.001964" ixy="0.000109" ixz="-0.001158" iyy="0.004354" iyz="0.000341" izz="0.005433"/>
    </inertial>
  </link>
  <joint name="panda_joint6" type="revolute">
    <origin rpy="1.5707963267948966 0 0" xyz="0 0 0"/>
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <axis xyz="0 0 1"/>
    <limit effort="12.0" lower="-0.0175" upper="3.7525" velocity="2.61"/>
  </joint>
  <link name="panda_link7">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.0535"/>
      <geometry>
        <cylinder radius="0.045" length="0.107"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.0535"/>
      <geometry>
        <cylinder radius="0.045" length="0.107"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="1.0517e-02 -4.252e-03 6.1597e-02"/>
      <mass value="0.735522"/>
      <inertia ixx="0.012516" ixy="-0.000428" ixz="-0.001196" iyy="0.010027" iyz="-0.000741" izz="0.004815"/>
    </inertial>
  </link>
  <joint name="panda_joint7" type="revolute">
    <origin rpy="1.5707963267948966 0 0" xyz="0.088 0 0"/>
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <axis xyz="0 0 1"/>
    <limit effort="12.0" lower="-2.8973" upper="2.8973" velocity="2.61"/>
  </joint>
  <link name="panda_link8">
    <inertial>
      <mass value="0"/>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="panda_joint8" type="fixed">
    <origin rpy="0 0 0" xyz="0 0 0.107"/>
    <parent link="panda_link7"/>
    <child link="panda_link8"/>
  </joint>
</robot>
