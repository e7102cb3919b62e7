<?xml version="1.0"?>
<robot name="disk_3f">
  <link name="base"/>
  <link name="f1_link1">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="6.25e-09" ixy="0" ixz="0" iyy="6.25e-06" iyz="0" izz="6.25e-06"/>
    </inertial>
  </link>
  <joint name="f1_joint1" type="revolute">
    <parent link="base"/>
    <child link="f1_link1"/>
    <origin xyz="6.123234e-18 0.1 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265359" upper="3.14159265359" effort="1" velocity="10"/>
  </joint>
  <link name="f1_link2">
    <inertial>
      <origin xyz="0.0225 0 0" rpy="0 0 0"/>
      <mass value="0.025"/>
      <inertia ixx="4.21875e-09" ixy="0" ixz="0" iyy="4.21875e-06" iyz="0" izz="4.21875e-06"/>
    </inertial>
  </link>
  <joint name="f1_joint2" type="revolute">
    <parent link="f1_link1"/>
    <child link="f1_link2"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="1" velocity="10"/>
  </joint>
  <link name="f2_link1">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="6.25e-09" ixy="0" ixz="0" iyy="6.25e-06" iyz="0" izz="6.25e-06"/>
    </inertial>
  </link>
  <joint name="f2_joint1" type="revolute">
    <parent link="base"/>
    <child link="f2_link1"/>
    <origin xyz="-0.0866025404 -0.05 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265359" upper="3.14159265359" effort="1" velocity="10"/>
  </joint>
  <link name="f2_link2">
    <inertial>
      <origin xyz="0.0225 0 0" rpy="0 0 0"/>
      <mass value="0.025"/>
      <inertia ixx="4.21875e-09" ixy="0" ixz="0" iyy="4.21875e-06" iyz="0" izz="4.21875e-06"/>
    </inertial>
  </link>
  <joint name="f2_joint2" type="revolute">
    <parent link="f2_link1"/>
    <child link="f2_link2"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="1" velocity="10"/>
  </joint>
  <link name="f3_link1">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="6.25e-09" ixy="0" ixz="0" iyy="6.25e-06" iyz="0" izz="6.25e-06"/>
    </inertial>
  </link>
  <joint name="f3_joint1" type="revolute">
    <parent link="base"/>
    <child link="f3_link1"/>
    <origin xyz="0.0866025404 -0.05 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265359" upper="3.14159265359" effort="1" velocity="10"/>
  </joint>
  <link name="f3_link2">
    <inertial>
      <origin xyz="0.0225 0 0" rpy="0 0 0"/>
      <mass value="0.025"/>
      <inertia ixx="4.21875e-09" ixy="0" ixz="0" iyy="4.21875e-06" iyz="0" izz="4.21875e-06"/>
    </inertial>
  </link>
  <joint name="f3_joint2" type="revolute">
    <parent link="f3_link1"/>
    <child link="f3_link2"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="1" velocity="10"/>
  </joint>
</robot>
