"""See a grasp in 3-D: one self-contained HTML page (works offline).

The page holds the hand's meshes at the grasp's joint angles, the object, the friction
cones, each fingertip-force ellipsoid at the optimal internal force and the acceleration
ellipsoid with its centre; open it in any browser (meshcat's viewer is inlined).  Writes
view_trifinger.html.
"""

import sys
import tempfile
from pathlib import Path

from planner import GraspAnalysis, full_search, load_hand
from planner.viz import view

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="dmgrasp-"))
out.mkdir(parents=True, exist_ok=True)
ga = GraspAnalysis.at(load_hand("trifinger"), [0.0, 0.0, 0.06], gravity="down")
res = full_search(ga)
page = view(ga, res, out / "view_trifinger.html")
print(f"status: {res.status}")
print(f"w_bar: {res.w_bar:.6f}")
print(f"page: {page.path}")
print(f"size [bytes]: {page.size_bytes}")
print(f"hand drawn from: {page.hand_source}")
print(f"triangles: {page.n_triangles}")
print(f"drawn: {', '.join(page.drawn)}")
