"""Gravity moves the set of reachable accelerations, it does not shrink it.

At one pose and one torque-realized internal force f_I the accelerations the torques can
produce are the ellipsoid { b + Γ_G u : ‖u‖ ≤ 1 }.  Gravity leaves Γ_G alone and moves the
centre by W_v̇⁻¹ v̇_Bg (the object's acceleration with zero torque); once the origin is
outside (η ≥ 1), the object cannot be accelerated in every direction: w̄_G = 0.  Writes
gravity.png (the three ellipsoids projected on the x–y acceleration plane).
"""

import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from planner import GraspAnalysis, load_hand
from planner.maps.plots import ellipse_points

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="dmgrasp-"))
out.mkdir(parents=True, exist_ok=True)
hand = load_hand("paper-2f")
f_I = GraspAnalysis.at(hand, [-0.02, 0.07]).f_I_for(0.8)  # f̂_I = 0.8 along equal tension
print(f"f_I [N]: {f_I[0]:.9f}")

fig, ax = plt.subplots(figsize=(5.5, 5))
for gravity, colour in (("none", "tab:blue"), ("down", "tab:red"), ("up", "tab:green")):
    m = GraspAnalysis.at(hand, [-0.02, 0.07], gravity=gravity).measures(f_I)
    print(f"{gravity} centre b: {' '.join(f'{x:.9f}' for x in m.b)}")
    print(f"{gravity} w_G: {m.w_G:.6f}")
    print(f"{gravity} eta: {m.eta:.6f}")
    print(f"{gravity} w_bar: {m.w_bar:.6f}")
    pts = ellipse_points(m.b[:2], m.Gamma_G[:2])  # the ellipsoid seen in the x–y plane
    ax.plot(pts[:, 0], pts[:, 1], color=colour, label=f"gravity {gravity}: η = {m.eta:.2f}")
    ax.plot(*m.b[:2], "o", color=colour)
ax.plot(0, 0, "k+", markersize=12, label="zero acceleration")
ax.set_xlabel("normalized acceleration x")
ax.set_ylabel("normalized acceleration y")
ax.set_aspect("equal")
ax.legend(loc="best", fontsize=8)
ax.set_title("paper-2f, f̂_I = 0.8: the same ellipse, moved")
fig.tight_layout()
fig.savefig(out / "gravity.png", dpi=110)
print(f"figure: {out / 'gravity.png'}")
