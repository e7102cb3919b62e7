"""Benchmark of the 3-D view: page size and generation time beside the solve, every hand.

For every bundled hand at its default pose under gravity (full search, 10 % friction
safety, so that every element is drawn) this measures, in the same run:

* the solve: ``GraspAnalysis.at`` + ``full_search`` [s];
* the view: ``planner.viz.view`` (visual geometry read from the URDF, scene, meshcat
  commands, page written) [s], first call and the median of the following ones;
* the page size [MB], and for URDF meshes the size the page would have with meshcat's
  raw STL files instead of the indexed meshes this project sends;
* the PNG through headless Chromium (start, load, wait, screenshot) [s], when installed.

Targets (issue 14): TriFinger page ≤ 5 MB; generation ≤ 2 s after the solve.

    python scripts/bench_view.py [--repeat 5] [--out /tmp/bench_view]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import pinocchio as pin

from planner import GraspAnalysis, full_search, load_hand
from planner.model.hand import BUNDLED
from planner.viz import HandGeometry, find_chromium, view
from planner.viz.geometry import hand_urdf_text, package_dirs
from planner.viz.render import screenshot


def raw_stl_geometry(hand) -> HandGeometry | None:
    """The URDF's visual geometry with the mesh file names kept (meshcat then inlines the
    STL files as they are) — the reference for the page size."""
    xml = hand_urdf_text(hand)
    if xml is None:
        gm = pin.buildGeomFromUrdf(hand.model, str(hand.spec.urdf), pin.GeometryType.VISUAL,
                                   package_dirs=package_dirs(hand))
    else:
        gm = pin.buildGeomFromUrdfString(hand.model, xml, pin.GeometryType.VISUAL,
                                         package_dirs=package_dirs(hand))
    if gm.ngeoms == 0:
        return None
    return HandGeometry(gm, "urdf-meshes", 0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--out", default=None, help="folder for the pages (default: a temp dir)")
    args = ap.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix="bench_view_"))
    out.mkdir(parents=True, exist_ok=True)
    chromium = find_chromium()
    print(f"pages in {out}; chromium: {chromium or 'not installed'}")
    head = (f"{'hand':10s} {'solve s':>8s} {'view 1st s':>10s} {'view med s':>10s} "
            f"{'page MB':>8s} {'raw-STL MB':>10s} {'triangles':>9s} {'PNG s':>6s}  status")
    print(head)
    print("-" * len(head))
    for name in BUNDLED:
        t0 = time.perf_counter()
        ga = GraspAnalysis.at(load_hand(name), gravity="down")
        res = full_search(ga, friction_safety=0.1)
        t_solve = time.perf_counter() - t0
        page = out / f"{name}.html"
        first = view(ga, res, page)
        times = [view(ga, res, page).time_s for _ in range(max(args.repeat - 1, 1))]
        raw = raw_stl_geometry(ga.hand)
        raw_mb = "-"
        if raw is not None:
            size = view(ga, res, out / f"{name}_rawstl.html", geometry=raw).size_bytes
            raw_mb = f"{size / 1e6:.2f}"
        t_png = "-"
        if chromium:
            t1 = time.perf_counter()
            screenshot(page, out / f"{name}.png")
            t_png = f"{time.perf_counter() - t1:.2f}"
        print(f"{name:10s} {t_solve:8.3f} {first.time_s:10.3f} {statistics.median(times):10.3f} "
              f"{first.size_bytes / 1e6:8.2f} {raw_mb:>10s} {first.n_triangles:9d} "
              f"{t_png:>6s}  {res.status}")


if __name__ == "__main__":
    main()
