"""A map of w̄_G* over a grid of object positions (what ``dmgrasp map`` does).

Every pose of a 15 × 15 grid is analysed and solved in batches (one CasADi graph for the
hand, neighbours as warm starts); unreachable poses and poses where no internal force is
friction-feasible stay in the table with their status.  Writes map.csv (one row per
pose), summary.json and the map's figure (PNG).
"""

import sys
import tempfile
from pathlib import Path

from planner import load_hand
from planner.maps.grid import PoseGrid, run_map

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="dmgrasp-"))
hand = load_hand("paper-2f")
grid = PoseGrid.build(hand, x=(-0.05, 0.01, 15), y=(0.04, 0.10, 15))
res = run_map(hand, grid, gravity="none", methods=("full",), out=out, quiet=True)
s = res.summary["full"]
best = max((r for r in res.rows if r["feasible"]), key=lambda r: r["w_bar"])
print(f"poses: {res.summary['poses']}")
print(f"reachable: {s['reachable']}")
print(f"feasible: {s['feasible']}")
print(f"omnidirectional: {s['omnidirectional']}")
print(f"best w_bar*: {best['w_bar']:.6f}")
print(f"best pose [m]: {best['x']:.6f} {best['y']:.6f}")
print(f"files: {', '.join(sorted(p.name for p in Path(out).iterdir()))}")
