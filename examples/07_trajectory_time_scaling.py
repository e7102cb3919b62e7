"""Three timings of one object trajectory: uniform, toppra and the exact convex profile.

The bundled sweep of paper-2f (models/trajectories/paper-2f_sweep.csv) is evaluated under
gravity: torques, friction and the internal force at every instant.  Then the same path is
timed three ways: the fastest uniform scaling of its timing (bisection), toppra's
reachability-analysis profile on a grid of the path parameter, and the exact time-optimal
profile of that grid — a second-order cone program with the exact friction cones, whose
optimum is a lower bound for every profile on the grid.  Writes profiles.csv (s, ṡ of both
profiles) and profiles.png.
"""

import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from planner import load_hand
from planner.trajectory import (
    convex_scaling,
    plan,
    read_waypoints,
    toppra_scaling,
    uniform_scaling,
)

ROOT = Path(__file__).resolve().parents[1]
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="dmgrasp-"))
out.mkdir(parents=True, exist_ok=True)
hand = load_hand("paper-2f")
waypoints = read_waypoints(hand, ROOT / "models" / "trajectories" / "paper-2f_sweep.csv")
traj = plan(hand, waypoints, gravity="down", n_instants=60)
uniform = uniform_scaling(traj)
toppra = toppra_scaling(traj, 0.0, n_grid=20)  # at rest at both ends
convex = convex_scaling(traj, 0.0, n_grid=20)  # the same grid and ends
print(f"nominal duration [s]: {traj.duration:.9f}")
print(f"uniform duration [s]: {uniform.min_duration:.9f}")
print(f"toppra duration [s]: {toppra.duration:.9f}")
print(f"convex duration [s]: {convex.duration:.9f}")
print(f"convex status: {convex.status.value}")
print(f"convex duality gap [s]: {convex.duality_gap:.1e}")
print(f"convex largest limit excess: {convex.max_violation:.1e}")
np.savetxt(out / "profiles.csv", np.column_stack([convex.grid, toppra.sd, convex.sd]),
           delimiter=",", header="s,sd_toppra,sd_convex", comments="")

fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(toppra.grid, toppra.sd, "o-", label=f"toppra: {toppra.duration:.4f} s")
ax.plot(convex.grid, convex.sd, "s-", label=f"exact convex: {convex.duration:.4f} s")
ax.set_xlabel("path parameter s")
ax.set_ylabel("path speed ṡ [1/s]")
ax.set_title(f"paper-2f sweep under gravity (uniform: {uniform.min_duration:.4f} s)")
ax.legend()
fig.tight_layout()
fig.savefig(out / "profiles.png", dpi=110)
print(f"figure: {out / 'profiles.png'}")
