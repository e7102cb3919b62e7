"""Study throughput (issue 6): `python scripts/bench_study.py [--n 20000]`.

Runs the same study (paper-2f, a box workspace of n positions, no gravity) with the basis
search and with the full search, in process (1 worker), with a 2-process pool, and on a
2-worker Dask LocalCluster; reports configurations per second and the Dask overhead
relative to the process pool.  Results go to results/bench_study.json.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import tempfile
import time
from pathlib import Path

from planner.studies import study

TEMPLATE = """
name = "bench-{method}"
[grid]
hand = ["paper-2f"]
gravity = ["none"]
method = ["{method}"]
objective = ["wbar"]
[workspace]
kind = "box"
x = [-0.05, 0.05, {nx}]
y = [0.05, 0.105, {ny}]
[run]
chunk_size = {chunk}
"""


def bench(method: str, n: int, chunk: int) -> dict:
    side = int(math.ceil(math.sqrt(n)))
    spec = study.parse_study(TEMPLATE.format(method=method, nx=side, ny=side, chunk=chunk))
    n_cfg = side * side
    out: dict = {"method": method, "configurations": n_cfg}
    for label, kw in (("serial", {"workers": 1}), ("pool2", {"workers": 2}),
                      ("dask2", {"dask_local": 2})):
        d = Path(tempfile.mkdtemp())
        t0 = time.perf_counter()
        study.run(spec, d, quiet=True, **kw)
        dt = time.perf_counter() - t0
        rows = study.status(d)
        shutil.rmtree(d)
        out[label] = {"seconds": dt, "configurations_per_s": n_cfg / dt,
                      "errors": rows["errors"]}
    out["dask_overhead_vs_pool"] = out["dask2"]["seconds"] / out["pool2"]["seconds"] - 1
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--chunk", type=int, default=8000)
    ap.add_argument("--out", default="results/bench_study.json")
    a = ap.parse_args()
    res = [bench(m, a.n, a.chunk) for m in ("basis", "full")]
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=2))
    for r in res:
        print(f"{r['method']:5s} {r['configurations']} configurations: " + ", ".join(
            f"{k} {r[k]['configurations_per_s']:,.0f}/s ({r[k]['seconds']:.1f} s)"
            for k in ("serial", "pool2", "dask2"))
            + f"; Dask overhead vs pool {100 * r['dask_overhead_vs_pool']:+.1f} %")


if __name__ == "__main__":
    main()
