"""Fig. 8 for any planar hand: `python scripts/fig8_workspace_maps.py [--hand H] [--n 41]`.

Chooses the fan apex from the reachable set, maps w̄_G (basis and full search) for the
three gravity cases and writes one figure per search.
"""

import argparse

from planner import load_hand, plots
from planner.maps.workspace import choose_fan_apex, workspace_maps

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--hand", default="paper-2f")
ap.add_argument("--n", type=int, default=41)
ap.add_argument("--prefix", default="fig8")
a = ap.parse_args()
hand = load_hand(a.hand)
fan, _ = choose_fan_apex(hand)
maps = workspace_maps(hand, fan, a.n)
for method in ("basis", "full"):
    fig = plots.map_panels(maps, "w_bar", method=method, suptitle=f"{hand.name}: {method} search")
    fig.savefig(f"{a.prefix}_{method}.png", dpi=200)
    print(f"wrote {a.prefix}_{method}.png")
