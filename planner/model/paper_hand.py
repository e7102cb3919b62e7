"""The link parameters of the bundled ``paper-2f`` hand (models/paper-2f/paper_2f.urdf is
written from them by scripts/make_paper_hand.py; planar-3f reuses its two fingers).

The joint limits are the paper's (Section IV-A); link lengths and masses are the project's
choice (see models/paper-2f/README.md for the calibration)."""

from __future__ import annotations

from planner.model.urdf import PlanarFingerGeometry, deg

LENGTHS = (0.062, 0.074)  # link 1, link 2 (joint 2 → pad centre) [m]
MASSES = (0.030, 0.070)  # [kg] (distal link includes the pad)


def geometry(lengths=LENGTHS, masses=MASSES) -> list[PlanarFingerGeometry]:
    """The two fingers of paper-2f: bases [m], link lengths [m], masses [kg], joint limits
    [rad]."""
    return [
        PlanarFingerGeometry("f1", (-0.025, -0.025), lengths, masses,
                             (deg(20), deg(-120)), (deg(180), deg(0))),
        PlanarFingerGeometry("f2", (0.025, -0.025), lengths, masses,
                             (deg(0), deg(0)), (deg(160), deg(120))),
    ]
