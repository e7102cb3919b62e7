"""Write models/planar-3f/planar_3f.urdf: the paper's two fingers plus a third, lower finger.

Fingers 1 and 2 are the calibrated fingers of `paper-2f` (same bases, links, limits);
finger 3 stands between them, below the object, and pushes on its bottom face, so the
internal-force space is 2n′ − 3 = 3 dimensional.  Run:  python scripts/make_planar_3f.py
"""

from pathlib import Path

from planner.model.paper_hand import LENGTHS, MASSES
from planner.model.paper_hand import geometry as paper_geometry
from planner.model.urdf import PlanarFingerGeometry, deg, planar_hand_urdf

THIRD = PlanarFingerGeometry("f3", (0.0, -0.045), (0.050, 0.045), (0.030, 0.050),
                             (deg(20), deg(-150)), (deg(160), deg(0)))

if __name__ == "__main__":
    out = Path(__file__).resolve().parents[1] / "models" / "planar-3f" / "planar_3f.urdf"
    out.write_text(planar_hand_urdf("planar_3f", paper_geometry(LENGTHS, MASSES) + [THIRD]))
    print(f"wrote {out}")
