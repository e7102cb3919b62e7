<!-- The MJCF twin of models/paper-2f/paper_2f.urdf: the same links, joints, limits and
     inertias, with the drive (gear 100, reflected rotor inertia 9.4e-10 x 100^2 as the
     joint armature, motor torque limits 0.06197 / 0.04564 N m after the gear) in MuJoCo's
     own elements.  dmgrasp compiles it with MuJoCo (tests/model/test_mjcf.py). -->
<mujoco model="paper_2f">
  <compiler angle="radian"/>
  <default>
    <joint type="hinge" axis="0 0 1" armature="9.4e-06"/>
    <motor gear="100"/>
    <default class="proximal">
      <motor ctrlrange="-0.0006197 0.0006197"/>
    </default>
    <default class="distal">
      <motor ctrlrange="-0.0004564 0.0004564"/>
    </default>
  </default>
  <worldbody>
    <body name="f1_link1" pos="-0.025 -0.025 0">
      <joint name="f1_joint1" range="0.349065850399 3.14159265359"/>
      <inertial pos="0.031 0 0" mass="0.03" diaginertia="9.61e-09 9.61e-06 9.61e-06"/>
      <body name="f1_link2" pos="0.062 0 0">
        <joint name="f1_joint2" range="-2.09439510239 0"/>
        <inertial pos="0.037 0 0" mass="0.07"
                  diaginertia="3.19433333e-08 3.19433333e-05 3.19433333e-05"/>
      </body>
    </body>
    <body name="f2_link1" pos="0.025 -0.025 0">
      <joint name="f2_joint1" range="0 2.79252680319"/>
      <inertial pos="0.031 0 0" mass="0.03" diaginertia="9.61e-09 9.61e-06 9.61e-06"/>
      <body name="f2_link2" pos="0.062 0 0">
        <joint name="f2_joint2" range="0 2.09439510239"/>
        <inertial pos="0.037 0 0" mass="0.07"
                  diaginertia="3.19433333e-08 3.19433333e-05 3.19433333e-05"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="f1_joint1" class="proximal"/>
    <motor joint="f1_joint2" class="distal"/>
    <motor joint="f2_joint1" class="proximal"/>
    <motor joint="f2_joint2" class="distal"/>
  </actuator>
</mujoco>
