"""Compare the current searches with the golden table recorded before the restructuring.

    python scripts/golden_compare.py [--hands paper-2f planar-3f trifinger allegro]
                                     [--limit N] [--solver ipm|ipopt] [--out report.json]

Rules (issue 9): every basis status the same; every feasible basis result equal to 1e-9
relative (f̂_I, w̄_G, w_G, η); every full result verified and its w̄_G (or w_G) ≥ golden −
1e-7 relative; statuses keep their meaning.  Poses the old code could not analyse must
still raise the same error.  Prints one line per hand and lists every violation.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository: tests.golden

from tests.golden import HANDS, compare, load_rows  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hands", nargs="+", default=list(HANDS))
    ap.add_argument("--limit", type=int, default=None)
    ap.add_argument("--solver", default="auto")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    failed = False
    report = []
    for h in args.hands:
        res = compare(h, load_rows(h, args.limit), args.solver)
        report.append(res)
        v = res["violations"]
        failed |= bool(v)
        gi = res["golden_infeasible"]
        print(f"{h:10s} rows {res['rows']:4d}  violations {len(v):3d}  basis f̂ max rel "
              f"{res['basis_rel_max']:.1e}, measures at golden f̂ "
              f"{res['basis_measure_rel_max']:.1e} (at new f̂ "
              f"{res['basis_measure_rel_max_new_fhat']:.1e})  full gain min "
              f"{res['full_gain_min']:.2e} "
              f"median {res['full_gain_median']}  golden points failing the exact test "
              f"{len(gi)} (worst {min((m for _, m in gi), default=0):.2e} N)  "
              f"({res['time_s']:.1f} s)")
        for item in v[:40]:
            print("   ", item)
    if args.out:
        Path(args.out).write_text(json.dumps(
            [{**r, "statuses": {str(k): c for k, c in r["statuses"].items()}} for r in report],
            indent=1, default=str))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
