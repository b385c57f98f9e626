<?xml version="1.0"?>
<!--
  Elephant Robotics MyCobot 320 M5 (2022) for hri-bench, written by the hri-bench authors.

  Where each number comes from
  ============================
  Kinematics (joint origins, rpy, axes): Elephant Robotics' public ROS 2 description
    (mycobot_ros2, package mycobot_description, urdf/mycobot_320_m5_2022/, BSD-2-Clause), as
    recorded in shared/notes/mycobot-320.md and cross-checked there against a fitted DH table
    (d = 0.173, 0, 0, 0.082, 0.09415, 0.055; a = 0, 0.13635, 0.1195, 0, 0, 0). At q = 0 the arm
    points straight up and the flange (link6) sits at (0, -0.137, 0.523) m in the base frame.
    No vendor file is copied: every number below is typed from those facts.
  Position limits: the firmware ranges of the pymycobot library (deg): J1 +-168, J2 +-135,
    J3 +-145, J4 +-145, J5 +-168, J6 +-180, converted to rad (4 decimals). They are tighter than
    the ROS 2 file's +-2.87/+-2.879/+-3.05 rad, and the real arm refuses targets beyond them.
  Velocity, acceleration, effort: NOT in the vendor files (placeholders 1000 / 0 there). Chosen
    by us for a plausible small servo arm: 2.0 rad/s and 4.0 rad/s^2 for J1-J3, 2.6 rad/s and
    6.0 rad/s^2 for J4-J6; effort 20 N m for J1-J3 and 6 N m for J4-J6, enough to hold the
    specified 1 kg payload at the 0.35 m reach (about 3.4 N m) plus the arm itself, with margin.
    `acceleration` is the URDF 1.2 attribute of <limit> (hence version="1.2" below).
  Masses: NOT in the vendor files. Chosen so that the total (3.15 kg) is near the product's
    stated weight of about 3.3 kg; camera 0.05 kg (a small USB webcam).
  Inertias: solid cylinders (boxes for the camera) of the collision primitives below, about
    their centres, I_axial = m r^2 / 2 and I_transverse = m (3 r^2 + l^2) / 12, with the inertial
    frame rotated so that its z axis is the cylinder axis.
  Geometry: cylinder radius / length per link from the fit to the vendor meshes in the shared
    note (base 0.0725/0.102, link1 0.043/0.106, link2 0.036/0.18, link3 0.0305/0.14, link4
    0.029/0.083, link5 0.029/0.0849, link6 0.026/0.0225). Placement is ours: each cylinder lies
    along its link's segment toward the next joint (base and link1 as the vertical column, link6
    as the flange disc behind the flange face). Visual and collision geometry are the same
    primitives; the vendor's COLLADA meshes are not redistributed.

  Camera mount convention
  =======================
  `camera_link` is fixed to the flange (link6), 0.02 m out along the flange's approach axis,
  with the same orientation as link6. It is an OPTICAL frame (REP 103 `_optical` convention):
    +z = optical axis = the flange's approach direction (link6 +z, pointing out of the flange),
    +x = image right, +y = image down.
  So a point p_cam in camera_link projects to pixel (fx * x / z + cx, fy * y / z + cy).
-->
<robot name="mycobot_320" version="1.2">
  <material name="elephant_white"><color rgba="0.92 0.92 0.90 1.0"/></material>
  <material name="elephant_grey"><color rgba="0.35 0.36 0.38 1.0"/></material>
  <material name="camera_black"><color rgba="0.08 0.08 0.09 1.0"/></material>

  <link name="base">
    <inertial>
      <origin xyz="0 0 0.066" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="2.1811e-3" ixy="0" ixz="0" iyy="2.1811e-3" iyz="0" izz="2.6281e-3"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.066" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0725" length="0.102"/></geometry>
      <material name="elephant_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.066" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0725" length="0.102"/></geometry>
    </collision>
  </link>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <mass value="0.55"/>
      <inertia ixx="7.6922e-4" ixy="0" ixz="0" iyy="7.6922e-4" iyz="0" izz="5.0847e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.043" length="0.106"/></geometry>
      <material name="elephant_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.043" length="0.106"/></geometry>
    </collision>
  </link>

  <!-- Upper arm: from J2 toward J3, which lies at (0.13635, 0, -0.086) in this frame. -->
  <link name="link2">
    <inertial>
      <origin xyz="0.068 0 -0.043" rpy="0 1.5708 0"/>
      <mass value="0.55"/>
      <inertia ixx="1.6632e-3" ixy="0" ixz="0" iyy="1.6632e-3" iyz="0" izz="3.5640e-4"/>
    </inertial>
    <visual>
      <origin xyz="0.068 0 -0.043" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.036" length="0.18"/></geometry>
      <material name="elephant_white"/>
    </visual>
    <collision>
      <origin xyz="0.068 0 -0.043" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.036" length="0.18"/></geometry>
    </collision>
  </link>

  <!-- Forearm: from J3 toward J4, which lies at (0.1195, 0, 0.082) in this frame. -->
  <link name="link3">
    <inertial>
      <origin xyz="0.06 0 0.041" rpy="0 1.5708 0"/>
      <mass value="0.40"/>
      <inertia ixx="7.4636e-4" ixy="0" ixz="0" iyy="7.4636e-4" iyz="0" izz="1.8605e-4"/>
    </inertial>
    <visual>
      <origin xyz="0.06 0 0.041" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.0305" length="0.14"/></geometry>
      <material name="elephant_white"/>
    </visual>
    <collision>
      <origin xyz="0.06 0 0.041" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.0305" length="0.14"/></geometry>
    </collision>
  </link>

  <!-- Wrist 1: toward J5 at (0, -0.09415, 0). -->
  <link name="link4">
    <inertial>
      <origin xyz="0 -0.047 0" rpy="1.5708 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="1.9608e-4" ixy="0" ixz="0" iyy="1.9608e-4" iyz="0" izz="1.0513e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.047 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.029" length="0.083"/></geometry>
      <material name="elephant_white"/>
    </visual>
    <collision>
      <origin xyz="0 -0.047 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.029" length="0.083"/></geometry>
    </collision>
  </link>

  <!-- Wrist 2: toward J6 at (0, 0.055, 0). -->
  <link name="link5">
    <inertial>
      <origin xyz="0 0.0275 0" rpy="1.5708 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="2.0273e-4" ixy="0" ixz="0" iyy="2.0273e-4" iyz="0" izz="1.0513e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0.0275 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.029" length="0.0849"/></geometry>
      <material name="elephant_white"/>
    </visual>
    <collision>
      <origin xyz="0 0.0275 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.029" length="0.0849"/></geometry>
    </collision>
  </link>

  <!-- Flange: the disc sits just behind the flange face (z = 0 of this frame). -->
  <link name="link6">
    <inertial>
      <origin xyz="0 0 -0.01125" rpy="0 0 0"/>
      <mass value="0.10"/>
      <inertia ixx="2.1119e-5" ixy="0" ixz="0" iyy="2.1119e-5" iyz="0" izz="3.3800e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.01125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.026" length="0.0225"/></geometry>
      <material name="elephant_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.01125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.026" length="0.0225"/></geometry>
    </collision>
  </link>

  <!-- USB webcam, 80 x 30 x 25 mm (x = image right, y = image down, z = optical axis). -->
  <link name="camera_link">
    <inertial>
      <origin xyz="0 0 -0.0075" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="6.3542e-6" ixy="0" ixz="0" iyy="2.9271e-5" iyz="0" izz="3.0417e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0075" rpy="0 0 0"/>
      <geometry><box size="0.08 0.03 0.025"/></geometry>
      <material name="camera_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0075" rpy="0 0 0"/>
      <geometry><box size="0.08 0.03 0.025"/></geometry>
    </collision>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0.173" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9322" upper="2.9322" velocity="2.0" acceleration="4.0" effort="20.0"/>
  </joint>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 -0.086 0" rpy="0 -1.5707963267948966 1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.3562" upper="2.3562" velocity="2.0" acceleration="4.0" effort="20.0"/>
  </joint>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.13635 0 -0.086" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5307" upper="2.5307" velocity="2.0" acceleration="4.0" effort="20.0"/>
  </joint>

  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.1195 0 0.082" rpy="0 0 1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5307" upper="2.5307" velocity="2.6" acceleration="6.0" effort="6.0"/>
  </joint>

  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 -0.09415 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9322" upper="2.9322" velocity="2.6" acceleration="6.0" effort="6.0"/>
  </joint>

  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0.055 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" velocity="2.6" acceleration="6.0" effort="6.0"/>
  </joint>

  <joint name="camera_joint" type="fixed">
    <parent link="link6"/>
    <child link="camera_link"/>
    <origin xyz="0 0 0.02" rpy="0 0 0"/>
  </joint>
</robot>
