<?xml version="1.0"?>
<!-- Two 4-joint fingers (yaw, roll, two pitches) facing each other across x = 0: a pinch that
     soft-finger contacts can hold (each finger turns its pad about the contact normal with
     its roll joint).  MJCF twin: soft_pinch.xml. -->
<robot name="soft_pinch">
  <link name="world"/>
  <link name="base_a"/>
  <joint name="a_mount" type="fixed">
    <parent link="world"/>
    <child link="base_a"/>
    <origin xyz="-0.07 0 0" rpy="0 0 0.0"/>
  </joint>
  <link name="a_yaw_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="2e-07" ixy="0" ixz="0" iyy="2e-07" iyz="0" izz="2e-07"/>
    </inertial>
  </link>
  <link name="a_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="2e-07" ixy="0" ixz="0" iyy="2e-07" iyz="0" izz="2e-07"/>
    </inertial>
  </link>
  <link name="a_prox_link">
    <inertial>
      <origin xyz="0.0225 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="6e-06" iyz="0" izz="6e-06"/>
    </inertial>
  </link>
  <link name="a_dist_link">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="6e-07" ixy="0" ixz="0" iyy="3e-06" iyz="0" izz="3e-06"/>
    </inertial>
  </link>
  <joint name="a_yaw" type="revolute">
    <parent link="base_a"/>
    <child link="a_yaw_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.0" upper="1.0" effort="1" velocity="10"/>
  </joint>
  <joint name="a_roll" type="revolute">
    <parent link="a_yaw_link"/>
    <child link="a_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="10"/>
  </joint>
  <joint name="a_prox" type="revolute">
    <parent link="a_roll_link"/>
    <child link="a_prox_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="0.5" effort="1" velocity="10"/>
  </joint>
  <joint name="a_dist" type="revolute">
    <parent link="a_prox_link"/>
    <child link="a_dist_link"/>
    <origin xyz="0.045 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="2.5" effort="1" velocity="10"/>
  </joint>
  <link name="base_b"/>
  <joint name="b_mount" type="fixed">
    <parent link="world"/>
    <child link="base_b"/>
    <origin xyz="0.07 0 0" rpy="0 0 3.141592653589793"/>
  </joint>
  <link name="b_yaw_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="2e-07" ixy="0" ixz="0" iyy="2e-07" iyz="0" izz="2e-07"/>
    </inertial>
  </link>
  <link name="b_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="2e-07" ixy="0" ixz="0" iyy="2e-07" iyz="0" izz="2e-07"/>
    </inertial>
  </link>
  <link name="b_prox_link">
    <inertial>
      <origin xyz="0.0225 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="6e-06" iyz="0" izz="6e-06"/>
    </inertial>
  </link>
  <link name="b_dist_link">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="6e-07" ixy="0" ixz="0" iyy="3e-06" iyz="0" izz="3e-06"/>
    </inertial>
  </link>
  <joint name="b_yaw" type="revolute">
    <parent link="base_b"/>
    <child link="b_yaw_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.0" upper="1.0" effort="1" velocity="10"/>
  </joint>
  <joint name="b_roll" type="revolute">
    <parent link="b_yaw_link"/>
    <child link="b_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="10"/>
  </joint>
  <joint name="b_prox" type="revolute">
    <parent link="b_roll_link"/>
    <child link="b_prox_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="0.5" effort="1" velocity="10"/>
  </joint>
  <joint name="b_dist" type="revolute">
    <parent link="b_prox_link"/>
    <child link="b_dist_link"/>
    <origin xyz="0.045 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="2.5" effort="1" velocity="10"/>
  </joint>
</robot>
