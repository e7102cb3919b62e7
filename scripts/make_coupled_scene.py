"""Write models/examples/coupled-3f/scene.xml: the coupled-3f hand holding its sphere at the
default pose, as a MuJoCo scene with the keyframe "grasp" (joint angles from dmgrasp's
inverse kinematics, the ball a free body touching the three pads).  The scene is what
``dmgrasp solve --mujoco-scene ... --keyframe grasp --object-body ball`` reads.

    python scripts/make_coupled_scene.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner import GraspAnalysis, load_hand

HERE = Path(__file__).resolve().parents[1] / "models" / "examples" / "coupled-3f"


def main() -> None:
    hand = load_hand(HERE / "hand.toml")
    ga = GraspAnalysis.at(hand, gravity="down")
    angles = hand.joint_angles(ga.state.q)
    order = [f"{p}_{j}" for p in "abc" for j in ("yaw", "prox", "mid", "dist")]
    pos = ga.state.position
    qpos = [angles[j] for j in order] + list(pos) + [1.0, 0.0, 0.0, 0.0]
    obj = hand.spec.object
    text = f"""<!-- The coupled-3f hand (coupled_3f.xml) holding its sphere at rest: the keyframe
     "grasp" has the joint angles of dmgrasp's inverse kinematics at the default object
     position, the ball touching the three pads (written by scripts/make_coupled_scene.py). -->
<mujoco model="coupled_3f_scene">
  <include file="coupled_3f.xml"/>
  <option timestep="0.001" cone="elliptic" impratio="10"/>
  <worldbody>
    <body name="ball" pos="{pos[0]:.9g} {pos[1]:.9g} {pos[2]:.9g}">
      <freejoint name="ball_joint"/>
      <geom name="ball" type="sphere" size="{obj.size[0]:.9g}" mass="{obj.mass:.9g}"
            friction="{obj.mu:.9g} 0.005 0.0001" margin="0.001" rgba="0.8 0.4 0.2 1"/>
    </body>
  </worldbody>
  <keyframe>
    <key name="grasp" qpos="{' '.join(f'{x:.12g}' for x in qpos)}"/>
  </keyframe>
</mujoco>
"""
    (HERE / "scene.xml").write_text(text)
    print(f"wrote {HERE / 'scene.xml'} (qpos {np.round(qpos, 4).tolist()})")


if __name__ == "__main__":
    main()
