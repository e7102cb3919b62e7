"""``dmgrasp capability``: the exact acceleration capability set at one object pose
(:func:`planner.capability.capability_set`).

    dmgrasp capability --hand paper-2f --object-position -0.02 0.07 --gravity down --json
    dmgrasp capability --hand trifinger --object-position 0 0 0.06 --cones exact
    dmgrasp capability --hand paper-2f --fixed-internal-force 0.25
"""

from __future__ import annotations

import numpy as np

from planner.cli import types
from planner.cli.grasp import analysis
from planner.cli.output import emit
from planner.options import Compare, Engine, Part, TorqueSet, choices

NAME = "capability"
HELP = "the exact acceleration capability set at one pose"
PARENTS = ("hand", "pose", "json")


def add_arguments(s) -> None:
    s.add_argument("--cones", default="linear", metavar="MODEL",
                   help="friction cones: linear (planar: the exact edges; spatial: 8 "
                        "inscribed facets), linear:N (N = 3 … 256 facets), or exact "
                        "(circular, SOCP)")
    s.add_argument("--part", choices=choices(Part), default=None,
                   help="full set (planar default) or the translational (spatial default) / "
                        "rotational part at a fixed other part")
    s.add_argument("--fixed-other", nargs="+", type=types.finite, default=None, metavar="A",
                   help="the other part held fixed [rad/s² or m/s²] (default 0)")
    s.add_argument("--fixed-internal-force", nargs="+", type=types.finite, default=None,
                   metavar="F", help="hold the torque-realized internal force f_I [N] "
                                     "(k numbers) fixed; default: free")
    s.add_argument("--torques", choices=choices(TorqueSet), default="box",
                   help="box limits |τ_j| ≤ τ_max,j [N·m] (default) or the paper's 2-norm ball")
    s.add_argument("--engine", choices=choices(Engine), default="auto",
                   help="linear cones: auto (default: double description for planar hands "
                        "with up to 8 joints, support LPs otherwise), double-description "
                        "(pycddlib), support-lp (iterative hull on HiGHS LPs) or pycapacity "
                        "(the reference)")
    s.add_argument("--volume-ratio", type=types.finite, default=0.99, metavar="R",
                   help="exact cones: stop when volume(inner)/volume(outer) ≥ R, in (0, 1) "
                        "(default 0.99)")
    s.add_argument("--compare", choices=choices(Compare), default="basis",
                   help="the paper's ellipsoid compared: at the basis-search (default) or "
                        "full-search internal force, or none")


def _fmt(x, spec=".4g") -> str:
    return "n/a" if x is None else format(x, spec)


def summary(res) -> str:
    """Human-readable summary of a :class:`~planner.capability.CapabilityResult`."""
    lines = [f"hand {res.hand}   object at {np.round(res.object_position, 5).tolist()} m   "
             f"gravity {res.gravity} m/s²",
             f"part {res.part} {list(res.coordinates)}   cones {res.cones}   torques "
             f"{res.torques}   status {res.status}"]
    if res.status == "infeasible":
        return "\n".join(lines + [res.message])
    g = res.guaranteed_acceleration
    weak = "n/a" if res.weakest_direction is None else \
        np.round(res.weakest_direction, 3).tolist()
    lines += [
        f"vertices {0 if res.vertices is None else len(res.vertices)}   facets "
        f"{0 if res.halfspaces_b is None else len(res.halfspaces_b)}   volume "
        f"{_fmt(res.volume)} (normalized), {_fmt(res.volume_si)} (SI)",
        f"inscribed radius {_fmt(res.inscribed_radius)} (normalized)   isotropy "
        f"{_fmt(res.isotropy)}   weakest direction "
        f"{weak}",
        f"guaranteed acceleration: linear {_fmt(g.get('linear'))} m/s², angular "
        f"{_fmt(g.get('angular'))} rad/s²",
        f"paper's ellipsoid: inside {res.ellipsoid_inside}   boundary outside "
        f"{_fmt(res.ellipsoid_outside_share)}   volume ratio {_fmt(res.ellipsoid_volume_ratio)}"
        + (f"   ({res.ellipsoid_message})" if res.ellipsoid_message else ""),
    ]
    c = res.certificate
    if c is not None:
        lines.append(f"engine {c.engine}: {c.n_supports} supports, facet gap "
                     f"{_fmt(c.max_facet_gap, '.1e')}, volume ratio {_fmt(c.volume_ratio)}, "
                     f"time {res.time_s * 1e3:.1f} ms")
    return "\n".join(lines)


def run(args) -> int:
    """Compute and print (text or ``--json``); 0 also for an empty set (status says it)."""
    from planner.capability.sets import capability_set

    res = capability_set(analysis(args), cones=args.cones, part=args.part,
                         fixed_other=args.fixed_other,
                         fixed_internal_force=args.fixed_internal_force,
                         torques=args.torques, engine=args.engine,
                         volume_ratio=args.volume_ratio, compare=args.compare)
    emit(res.to_dict(), "capability") if args.json else print(summary(res))
    return 0
