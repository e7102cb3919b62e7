"""Calibrate the paper hand's torque limits and write them into models/paper-2f/hand.toml.

Targets (paper, Section IV-B, object at [-0.02, 0.07] m, no gravity):
f_Imax = 0.362 N and smallest feasible f̂_I = 0.509.  Procedure: planner.calibrate
(bisection on the distal/proximal torque ratio for the threshold, then a common scale for
f_Imax).  The limits are rounded to 4 significant digits and re-checked.

Run:  python scripts/make_paper_hand.py && python scripts/calibrate_paper_hand.py
"""

import re

from planner import GraspAnalysis, basis_search
from planner.calibrate import calibrate_torque_limits, threshold_sensitivity
from planner.model.hand import Hand, resolve_hand_path
from planner.model.spec import load_spec

POSITION = (-0.02, 0.07)

if __name__ == "__main__":
    path = resolve_hand_path("paper-2f")
    # resolve to the source tree when installed in editable mode
    spec = load_spec(path)
    cal = calibrate_torque_limits(spec, POSITION, f_I_max=0.362, f_hat_min=0.509)
    tau1, tau2 = float(f"{cal.proximal:.4g}"), float(f"{cal.distal:.4g}")
    text = path.read_text()
    text = re.sub(r"torque_limits = \[[^\]]*\]", f"torque_limits = [{tau1}, {tau2}]", text)
    path.write_text(text)
    res = basis_search(GraspAnalysis.at(Hand(load_spec(path)), POSITION))
    print(f"bisection iterations      {cal.iterations}")
    print(f"torque limits (rounded)   proximal {tau1} N·m, distal {tau2} N·m")
    print(f"f_Imax                    {res.f_I_max:.5f} N   (target 0.362 ± 1 %)")
    print(f"smallest feasible f̂_I     {res.f_hat:.5f}     (target 0.509 ± 0.01)")
    ratios = [0.4, 0.6, 0.8, 1.0, 1.2, 1.5]
    sens = threshold_sensitivity(spec, POSITION, ratios)
    print("threshold vs distal/proximal ratio: " +
          ", ".join(f"{r}: {t:.3f}" for r, t in zip(ratios, sens, strict=True)))
