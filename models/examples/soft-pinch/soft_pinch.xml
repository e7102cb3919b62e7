<!-- The MJCF twin of soft_pinch.urdf (same frames, joints, limits and inertias). -->
<mujoco model="soft_pinch">
  <compiler angle="radian"/>
  <default>
    <joint type="hinge" armature="2e-06"/>
    <motor gear="50" ctrlrange="-0.004 0.004"/>
  </default>
  <worldbody>
    <body name="a_yaw_link" pos="-0.07 0 0">
      <joint name="a_yaw" axis="0 0 1" range="-1.0 1.0"/>
      <inertial pos="0 0 0" mass="0.01" diaginertia="2e-07 2e-07 2e-07"/>
      <body name="a_roll_link" pos="0 0 0">
        <joint name="a_roll" axis="1 0 0" range="-1.5 1.5"/>
        <inertial pos="0 0 0" mass="0.01" diaginertia="2e-07 2e-07 2e-07"/>
        <body name="a_prox_link" pos="0 0 0">
          <joint name="a_prox" axis="0 1 0" range="-2.5 0.5"/>
          <inertial pos="0.0225 0 0" mass="0.03" diaginertia="1e-06 6e-06 6e-06"/>
          <body name="a_dist_link" pos="0.045 0 0">
            <joint name="a_dist" axis="0 1 0" range="-0.5 2.5"/>
            <inertial pos="0.02 0 0" mass="0.02" diaginertia="6e-07 3e-06 3e-06"/>
          </body>
        </body>
      </body>
    </body>
    <body name="b_yaw_link" pos="0.07 0 0" quat="0 0 0 1">
      <joint name="b_yaw" axis="0 0 1" range="-1.0 1.0"/>
      <inertial pos="0 0 0" mass="0.01" diaginertia="2e-07 2e-07 2e-07"/>
      <body name="b_roll_link" pos="0 0 0">
        <joint name="b_roll" axis="1 0 0" range="-1.5 1.5"/>
        <inertial pos="0 0 0" mass="0.01" diaginertia="2e-07 2e-07 2e-07"/>
        <body name="b_prox_link" pos="0 0 0">
          <joint name="b_prox" axis="0 1 0" range="-2.5 0.5"/>
          <inertial pos="0.0225 0 0" mass="0.03" diaginertia="1e-06 6e-06 6e-06"/>
          <body name="b_dist_link" pos="0.045 0 0">
            <joint name="b_dist" axis="0 1 0" range="-0.5 2.5"/>
            <inertial pos="0.02 0 0" mass="0.02" diaginertia="6e-07 3e-06 3e-06"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="a_yaw"/>
    <motor joint="a_roll"/>
    <motor joint="a_prox"/>
    <motor joint="a_dist"/>
    <motor joint="b_yaw"/>
    <motor joint="b_roll"/>
    <motor joint="b_prox"/>
    <motor joint="b_dist"/>
  </actuator>
</mujoco>
