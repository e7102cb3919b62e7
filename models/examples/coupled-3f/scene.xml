<!-- The coupled-3f hand (coupled_3f.xml) holding its sphere at rest: the keyframe
     "grasp" has the joint angles of dmgrasp's inverse kinematics at the default object
     position, the ball touching the three pads (written by scripts/make_coupled_scene.py). -->
<mujoco model="coupled_3f_scene">
  <include file="coupled_3f.xml"/>
  <option timestep="0.001" cone="elliptic" impratio="10"/>
  <worldbody>
    <body name="ball" pos="0 0 0.008">
      <freejoint name="ball_joint"/>
      <geom name="ball" type="sphere" size="0.02" mass="0.03"
            friction="0.8 0.005 0.0001" margin="0.001" rgba="0.8 0.4 0.2 1"/>
    </body>
  </worldbody>
  <keyframe>
    <key name="grasp" qpos="0 1.01284712215 0.167641118149 0.167641118149 -2.64116841023e-06 0.997632955734 0.236626725286 0.0584515778878 2.64116841023e-06 0.997632955734 0.236626725286 0.0584515778878 0 0 0.008 1 0 0 0"/>
  </keyframe>
</mujoco>
