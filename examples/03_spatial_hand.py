"""A spatial hand: TriFinger holding a sphere under gravity.

The same calls as for a planar hand, with a 3-D position [m] and a roll-pitch-yaw
orientation [rad]: three point contacts give a 3·3 − 6 = 3-dimensional internal-force
space, the object has 6 acceleration directions, and every friction cone is circular
(the exact ellipsoid-in-cone test).
"""

from planner import GraspAnalysis, full_search, load_hand

hand = load_hand("trifinger")
ga = GraspAnalysis.at(hand, [0.0, 0.0, 0.06], [0.0, 0.0, 0.3], gravity="down")
res = full_search(ga)
print(f"k: {ga.k}")
print(f"acceleration directions m: {ga.matrices.m}")
print(f"status: {res.status}")
print(f"f_I [N]: {' '.join(f'{x:.9f}' for x in res.f_I)}")
print(f"w_G: {res.w_G:.6f}")
print(f"eta: {res.eta:.6f}")
print(f"w_bar: {res.w_bar:.6f}")
print(f"smallest friction margin [N]: {min(res.friction_margin):.3e}")
print(f"joint angles [rad]: {' '.join(f'{q:.6f}' for q in res.joint_angles)}")
