"""The exact set of object accelerations under box torque limits and friction.

The paper's ellipsoid bounds the torques by a ball ‖W_τ⁻¹ τ‖ ≤ 1 and fixes the internal
force.  Real joints have box limits |τ_j| ≤ τ_max,j, and the internal force may change
with the acceleration asked for: the accelerations the hand can then produce without
slipping form a polytope (planar hands: in the 3-D space of (ẍ, ÿ, θ̈)).  Writes
vertices.csv (the polytope's vertices, normalized coordinates x = W_v̇⁻¹ v̇) and
capability.png (its x–y projection with the basis search's ellipsoid).
"""

import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from planner import GraspAnalysis, basis_search, capability_set, load_hand
from planner.capability.plots import projection
from planner.maps.plots import ellipse_points

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="dmgrasp-"))
out.mkdir(parents=True, exist_ok=True)
ga = GraspAnalysis.at(load_hand("paper-2f"), [-0.02, 0.07], gravity="none")
cap = capability_set(ga)  # planar: the full 3-D set, linear (= exact) planar cones
print(f"status: {cap.status}")
print(f"vertices: {len(cap.vertices)}")
print(f"volume [normalized]: {cap.volume:.9f}")
print(f"inscribed radius [normalized]: {cap.inscribed_radius:.6f}")
print(f"guaranteed linear acceleration [m/s^2]: {cap.guaranteed_acceleration['linear']:.6f}")
print(f"guaranteed angular acceleration [rad/s^2]: "
      f"{cap.guaranteed_acceleration['angular']:.6f}")
print(f"basis ellipsoid inside the set: {cap.ellipsoid_inside}")
np.savetxt(out / "vertices.csv", cap.vertices, delimiter=",", header="x,y,theta",
           comments="")

fig, ax = plt.subplots(figsize=(5.5, 5))
projection(cap, ax=ax, label="capability set (box torques, friction)")
m = ga.measures(basis_search(ga).f_I)
pts = ellipse_points(m.b[:2], m.Gamma_G[:2])
ax.plot(pts[:, 0], pts[:, 1], "--", color="tab:blue", label="ellipsoid of the basis search")
ax.set_xlabel("normalized acceleration x")
ax.set_ylabel("normalized acceleration y")
ax.set_aspect("equal")
ax.legend(loc="lower left", fontsize=8)
fig.tight_layout()
fig.savefig(out / "capability.png", dpi=110)
print(f"figure: {out / 'capability.png'}")
