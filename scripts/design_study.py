"""The bundled design study (issue 12): paper-2f's link-length and torque ratios scored by
the global index — writes results/design/{design.csv, design.json, design.png, report.md}.

    python scripts/design_study.py [--out results/design] [--gravity none] [--quick]
"""

from __future__ import annotations

import argparse

from planner.studies.design import run_design_study


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="results/design")
    ap.add_argument("--gravity", default="none")
    ap.add_argument("--quick", action="store_true", help="3 × 3 designs on an 8 × 5 grid")
    a = ap.parse_args()
    kw = {"rho_L": [0.8, 1.19355, 1.6], "rho_tau": [0.5, 0.736485, 1.0],
          "grid": (8, 5)} if a.quick else {}
    st = run_design_study(a.out, gravity=a.gravity, **kw)
    b, p = st.best, st.paper
    print(f"{len(st.rows)} designs in {st.time_s:.1f} s; bundled (l2/l1 {p['rho_L']:.3g}, "
          f"τ2/τ1 {p['rho_tau']:.3g}) mean w̄_G* {p['mean']:.5g}; best (l2/l1 {b['rho_L']:.3g},"
          f" τ2/τ1 {b['rho_tau']:.3g}) {b['mean']:.5g} → {st.files['report']}")


if __name__ == "__main__":
    main()
