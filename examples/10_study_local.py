"""A scripted study: a grid of configurations, run in parallel, read back as a table.

The study file names the hands and the parameter grids (here μ × gravity × method over
four object positions of planar-3f); the study is their Cartesian product, computed chunk
by chunk into Parquet files that an interrupted run resumes.  Two local worker processes
compute it here; ``dmgrasp study run FILE --out DIR --dask-local 2`` or ``--scheduler
tcp://HOST:PORT`` run the same study on Dask.  Writes study.toml and the results folder.
"""

import sys
import tempfile
from pathlib import Path

from planner.studies import study

STUDY = """name = "example-study"
[grid]
hand = ["planar-3f"]
mu = [0.6, 0.8]
gravity = ["none", "up"]
method = ["basis", "full"]
[workspace]
kind = "list"
points = [[-0.01, 0.075], [0.0, 0.075], [-0.01, 0.085], [-0.02, 0.07]]
[run]
chunk_size = 4
"""


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="dmgrasp-"))
    out.mkdir(parents=True, exist_ok=True)
    (out / "study.toml").write_text(STUDY)
    study.run(out / "study.toml", out / "results", workers=2, quiet=True)
    info = study.status(out / "results")
    table = study.load(out / "results").to_pandas()  # pyarrow Table → pandas DataFrame
    print(f"chunks: {info['chunks']}")
    print(f"complete: {info['complete']}")
    print(f"rows: {len(table)}")
    feasible = table[table["feasible"]]
    for (method, gravity), group in feasible.groupby(["method", "gravity"]):
        print(f"mean w_bar {method} gravity {gravity}: {group['w_bar'].mean():.6f}")
    row = table[(table.method == "full") & (table.mu == 0.8) & (table.gravity == "none")].iloc[0]
    print(f"full, mu 0.8, no gravity, at [m]: {row['x']:.3f} {row['y']:.3f}")
    print(f"full, mu 0.8, no gravity, w_bar: {row['w_bar']:.9f}")


if __name__ == "__main__":  # the pool's worker processes import this file: run only here
    main()
