"""A grasp read from a MuJoCo simulation state, with no inverse kinematics.

The coupled-3f scene (models/examples/coupled-3f/scene.xml) holds a ball in its keyframe
"grasp".  ``planner.mujoco.grasp_from_state`` takes the state's joint angles, the contacts
MuJoCo reports between each finger and the ball (point, normal, μ of the pair) and the
ball's pose, mass and inertia, and gives the same analysis as a hand spec would.
"""

from pathlib import Path

import mujoco

from planner import full_search
from planner.mujoco import grasp_from_state

ROOT = Path(__file__).resolve().parents[1]
folder = ROOT / "models" / "examples" / "coupled-3f"
model = mujoco.MjModel.from_xml_path(str(folder / "scene.xml"))
data = mujoco.MjData(model)
mujoco.mj_resetDataKeyframe(model, data, model.key("grasp").id)
ga = grasp_from_state(model, data, object_body="ball", spec=folder / "hand.toml")
res = full_search(ga)
print(f"fingers: {ga.hand.n_fingers}")
for i, point in enumerate(ga.state.contacts):
    print(f"contact {i} [m]: {' '.join(f'{x:.9f}' for x in point)}")
print(f"object position [m]: {' '.join(f'{x:.9f}' for x in ga.state.position)}")
print(f"mu: {ga.matrices.mu:.6f}")
print(f"status: {res.status}")
print(f"w_G: {res.w_G:.6f}")
print(f"eta: {res.eta:.6f}")
print(f"w_bar: {res.w_bar:.6f}")
