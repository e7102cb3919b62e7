"""Write models/paper-2f/paper_2f.urdf from the link parameters below.

The joint limits are the paper's (Section IV-A); link lengths and masses are our choice
(Table I of the paper did not survive) — see models/paper-2f/README.md for the calibration.
Run:  python scripts/make_paper_hand.py
"""

from pathlib import Path

from planner.model.urdf import PlanarFingerGeometry, deg, planar_hand_urdf

LENGTHS = (0.062, 0.074)  # link 1, link 2 (joint 2 → pad centre) [m]
MASSES = (0.030, 0.070)  # [kg] (distal link includes the pad)


def geometry(lengths=LENGTHS, masses=MASSES):
    return [
        PlanarFingerGeometry("f1", (-0.025, -0.025), lengths, masses,
                             (deg(20), deg(-120)), (deg(180), deg(0))),
        PlanarFingerGeometry("f2", (0.025, -0.025), lengths, masses,
                             (deg(0), deg(0)), (deg(160), deg(120))),
    ]


if __name__ == "__main__":
    out = Path(__file__).resolve().parents[1] / "models" / "paper-2f" / "paper_2f.urdf"
    out.write_text(planar_hand_urdf("paper_2f", geometry()))
    print(f"wrote {out}")
