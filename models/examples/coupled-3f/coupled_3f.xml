<!-- coupled-3f: three 4-joint fingers around a sphere, each driven differently (the
     bundled example of hands as they are built; tests/model/test_hands_as_built.py):
     finger a: distal joint rigidly coupled to the middle one by an <equality joint> (a
       linkage), motors on yaw, proximal and middle joints;
     finger b: a flexor tendon over the proximal, middle and distal joints (one fixed-tendon
       actuator, moment arms 10 / 8 / 6 mm) beside motors on the yaw, middle and distal joints;
     finger c: a passive distal joint held by a spring (0.02 N m/rad about 0.5 rad), motors
       on the other three. -->
<mujoco model="coupled_3f">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <joint type="hinge" armature="1e-06"/>
    <geom friction="0.8 0.005 0.0001"/>
    <motor gear="50" ctrlrange="-0.006 0.006"/>
  </default>
  <worldbody>
    <body name="a_base" pos="-0.070000 -0.000000 0.1" quat="1.000000000 0 0 0.000000000">
      <geom type="cylinder" size="0.012 0.006" contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>
      <body name="a_yaw_link">
        <joint name="a_yaw" axis="0 0 1" range="-1.0 1.0"/>
        <inertial pos="0 0 0" mass="0.01" diaginertia="2e-07 2e-07 2e-07"/>
        <body name="a_prox_link">
          <joint name="a_prox" axis="0 1 0" range="-1.5 1.5"/>
          <inertial pos="0.0225 0 0" mass="0.03" diaginertia="1e-06 6e-06 6e-06"/>
          <geom type="capsule" fromto="0 0 0 0.045 0 0" size="0.007" rgba="0.6 0.6 0.65 1"/>
          <body name="a_mid_link" pos="0.045 0 0">
            <joint name="a_mid" axis="0 1 0" range="-0.3 2.0"/>
            <inertial pos="0.0175 0 0" mass="0.02" diaginertia="6e-07 3e-06 3e-06"/>
            <geom type="capsule" fromto="0 0 0 0.035 0 0" size="0.006" rgba="0.6 0.6 0.65 1"/>
            <body name="a_dist_link" pos="0.035 0 0">
              <joint name="a_dist" axis="0 1 0" range="-0.3 2.0"/>
              <inertial pos="0.015 0 0" mass="0.015" diaginertia="4e-07 2e-06 2e-06"/>
              <geom type="capsule" fromto="0 0 0 0.022 0 0" size="0.008" rgba="0.6 0.6 0.65 1"/>
              <site name="a_tip" pos="0.022 0 0" size="0.004"/>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="b_base" pos="0.035000 -0.060622 0.1" quat="0.500000000 0 0 0.866025404">
      <geom type="cylinder" size="0.012 0.006" contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>
      <body name="b_yaw_link">
        <joint name="b_yaw" axis="0 0 1" range="-1.0 1.0"/>
        <inertial pos="0 0 0" mass="0.01" diaginertia="2e-07 2e-07 2e-07"/>
        <body name="b_prox_link">
          <joint name="b_prox" axis="0 1 0" range="-1.5 1.5"/>
          <inertial pos="0.0225 0 0" mass="0.03" diaginertia="1e-06 6e-06 6e-06"/>
          <geom type="capsule" fromto="0 0 0 0.045 0 0" size="0.007" rgba="0.6 0.6 0.65 1"/>
          <body name="b_mid_link" pos="0.045 0 0">
            <joint name="b_mid" axis="0 1 0" range="-0.3 2.0"/>
            <inertial pos="0.0175 0 0" mass="0.02" diaginertia="6e-07 3e-06 3e-06"/>
            <geom type="capsule" fromto="0 0 0 0.035 0 0" size="0.006" rgba="0.6 0.6 0.65 1"/>
            <body name="b_dist_link" pos="0.035 0 0">
              <joint name="b_dist" axis="0 1 0" range="-0.3 2.0"/>
              <inertial pos="0.015 0 0" mass="0.015" diaginertia="4e-07 2e-06 2e-06"/>
              <geom type="capsule" fromto="0 0 0 0.022 0 0" size="0.008" rgba="0.6 0.6 0.65 1"/>
              <site name="b_tip" pos="0.022 0 0" size="0.004"/>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="c_base" pos="0.035000 0.060622 0.1" quat="-0.500000000 0 0 0.866025404">
      <geom type="cylinder" size="0.012 0.006" contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>
      <body name="c_yaw_link">
        <joint name="c_yaw" axis="0 0 1" range="-1.0 1.0"/>
        <inertial pos="0 0 0" mass="0.01" diaginertia="2e-07 2e-07 2e-07"/>
        <body name="c_prox_link">
          <joint name="c_prox" axis="0 1 0" range="-1.5 1.5"/>
          <inertial pos="0.0225 0 0" mass="0.03" diaginertia="1e-06 6e-06 6e-06"/>
          <geom type="capsule" fromto="0 0 0 0.045 0 0" size="0.007" rgba="0.6 0.6 0.65 1"/>
          <body name="c_mid_link" pos="0.045 0 0">
            <joint name="c_mid" axis="0 1 0" range="-0.3 2.0"/>
            <inertial pos="0.0175 0 0" mass="0.02" diaginertia="6e-07 3e-06 3e-06"/>
            <geom type="capsule" fromto="0 0 0 0.035 0 0" size="0.006" rgba="0.6 0.6 0.65 1"/>
            <body name="c_dist_link" pos="0.035 0 0">
              <joint name="c_dist" axis="0 1 0" range="-0.3 2.0" stiffness="0.02" springref="0.5"/>
              <inertial pos="0.015 0 0" mass="0.015" diaginertia="4e-07 2e-06 2e-06"/>
              <geom type="capsule" fromto="0 0 0 0.022 0 0" size="0.008" rgba="0.6 0.6 0.65 1"/>
              <site name="c_tip" pos="0.022 0 0" size="0.004"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="b_flexor">
      <joint joint="b_prox" coef="0.01"/>
      <joint joint="b_mid" coef="0.008"/>
      <joint joint="b_dist" coef="0.006"/>
    </fixed>
  </tendon>
  <equality>
    <joint name="a_linkage" joint1="a_dist" joint2="a_mid" polycoef="0 1 0 0 0"/>
  </equality>
  <actuator>
    <motor name="a_yaw_motor" joint="a_yaw"/>
    <motor name="a_prox_motor" joint="a_prox"/>
    <motor name="a_mid_motor" joint="a_mid"/>
    <motor name="b_yaw_motor" joint="b_yaw"/>
    <general name="b_flexor_drive" tendon="b_flexor" gear="1" forcerange="-30 30"/>
    <motor name="b_mid_motor" joint="b_mid"/>
    <motor name="b_dist_motor" joint="b_dist"/>
    <motor name="c_yaw_motor" joint="c_yaw"/>
    <motor name="c_prox_motor" joint="c_prox"/>
    <motor name="c_mid_motor" joint="c_mid"/>
  </actuator>
</mujoco>
