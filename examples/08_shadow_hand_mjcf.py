"""A real hand as it is built: the Shadow Dexterous Hand, read from its MJCF.

MuJoCo compiles gymnasium-robotics' model (includes, default classes, meshes); dmgrasp
builds the pinocchio model of the hand from the compiled model, reads gears, armature and
force ranges from the actuators, locks the wrist and the two unused fingers, and couples
FFJ0/MFJ0 to FFJ1/MFJ1 as the tendon does (0.00705 q₀ − 0.00805 q₁ = 0).  The analysis
then runs in the independent coordinates θ (models/examples/shadow-hand/hand.toml).
Needs ``pip install gymnasium-robotics`` (the model files).
"""

from pathlib import Path

from planner import GraspAnalysis, basis_search, full_search, load_hand

ROOT = Path(__file__).resolve().parents[1]
hand = load_hand(ROOT / "models" / "examples" / "shadow-hand" / "hand.toml")
ga = GraspAnalysis.at(hand, gravity="down")
basis, full = basis_search(ga), full_search(ga)
angles = hand.joint_angles(ga.state.q)
print(f"free joints: {len(hand.q_joints)}")
print(f"locked joints: {len(hand.locked)}")
print(f"coordinates: {hand.n_joints}")
print(f"actuators: {hand.n_inputs}")
print(f"dependent joints: {' '.join(hand.coordinates.dependent)}")
for joint in ("robot0:FFJ0", "robot0:FFJ1", "robot0:MFJ0", "robot0:MFJ1"):
    print(f"angle {joint} [rad]: {angles[joint]:.9f}")
print(f"basis status: {basis.status}")
print(f"basis w_bar: {basis.w_bar:.6f}")
print(f"full status: {full.status}")
print(f"full w_bar: {full.w_bar:.6f}")
