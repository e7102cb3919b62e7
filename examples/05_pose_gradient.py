"""The exact gradient of the optimal measure with respect to the object pose.

``full_search(ga, gradient=True)`` differentiates the optimum w̄_G* by the envelope
theorem at a KKT-polished point: joint angles by the implicit-function theorem, the
dynamics by pinocchio's derivatives, the reduction by CasADi's forward AD — no finite
differences.  A step of 1 mm along the gradient (x, y only) then raises w̄_G* by about
‖∇‖ · 1 mm, as the first-order prediction says.
"""

import numpy as np

from planner import GraspAnalysis, full_search, load_hand

hand = load_hand("paper-2f")
ga = GraspAnalysis.at(hand, [-0.02, 0.07], gravity="none")
res = full_search(ga, gradient=True)
grad = res.gradient
print(f"w_bar*: {res.w_bar:.9f}")
for name, unit, value in zip(grad.names, grad.units, grad.values, strict=True):
    print(f"d w_bar*/d {name} [per {unit}]: {value:.6f}")
print(f"active constraints: {', '.join(grad.active) or 'none'}")
print(f"stationarity: {grad.stationarity:.1e}")

step = 1e-3 * grad.values[:2] / np.linalg.norm(grad.values[:2])  # 1 mm uphill, angle fixed
moved = GraspAnalysis.at(hand, ga.state.position + step, ga.state.angle, gravity="none")
after = full_search(moved).w_bar
print(f"predicted w_bar* after 1 mm: {res.w_bar + grad.values[:2] @ step:.6f}")
print(f"w_bar* after 1 mm: {after:.6f}")
