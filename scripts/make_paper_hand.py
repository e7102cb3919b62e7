"""Write models/paper-2f/paper_2f.urdf from the link parameters of planner.model.paper_hand.

The joint limits are the paper's (Section IV-A); link lengths and masses are our choice
(Table I of the paper did not survive) — see models/paper-2f/README.md for the calibration.
Run:  python scripts/make_paper_hand.py
"""

from pathlib import Path

from planner.model.paper_hand import geometry
from planner.model.urdf import planar_hand_urdf

if __name__ == "__main__":
    out = Path(__file__).resolve().parents[1] / "models" / "paper-2f" / "paper_2f.urdf"
    out.write_text(planar_hand_urdf("paper_2f", geometry()))
    print(f"wrote {out}")
