"""Shared test helpers: random configurations and the closed-form face data of a grasp."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from planner import GraspAnalysis, PlannerError
from planner.options import SearchOptions
from planner.search.problem import ProblemData

PAPER_POSITION = (-0.02, 0.07)


def random_positions(hand, n: int, seed: int = 0, gravity="none"):
    """n object positions where the planar grasp is reachable and regular, analysed."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        p = rng.uniform([-0.07, 0.0], [0.07, 0.14])
        try:
            out.append(GraspAnalysis.at(hand, p, gravity=gravity))
        except PlannerError:
            continue
    return out


def random_gravity(rng) -> np.ndarray:
    """A random in-plane gravity vector of magnitude 9.81 m/s²."""
    a = rng.uniform(0, 2 * np.pi)
    return 9.81 * np.array([np.cos(a), np.sin(a), 0.0])


def face_data(ga, n_dirs: int | None = None, friction_safety: float = 0.0):
    """Closed forms of one configuration: R, B, b_g, Q0inv, w_G0 and the cone faces
    (α, β, κ): planar the two exact edges, spatial the outer polyhedral cone of ``n_dirs``
    faces (default 32), with face_margins(f) and w_bar_w_G_eta(f)."""
    data = ProblemData(ga.batch, SearchOptions.parse(friction_safety=friction_safety))
    v = {k: np.asarray(x)[0] for k, x in data.values.items()}
    if data.structure.spatial:
        a, b, k = data.polyhedral_faces(inner=False, n_dirs=n_dirs or 32)
    else:
        a, b, k = data.planar_faces
    alpha, beta, kappa = a[0], b[0], k[0]
    m = data.structure.m

    def face_margins(f):
        f = np.asarray(f, dtype=float)
        s2 = 1.0 - f @ v["R"] @ f
        if s2 < 0:
            return np.full(alpha.shape, -np.inf)
        return alpha + beta @ f - kappa * np.sqrt(s2)

    def w_bar_w_G_eta(f):
        f = np.asarray(f, dtype=float)
        s2 = 1.0 - f @ v["R"] @ f
        if s2 <= 0:
            return 0.0, 0.0, float("inf")
        bb = v["b_g"] + v["B"] @ f
        eta = float(bb @ v["Q0inv"] @ bb) / s2
        w_G = float(v["w_G0"]) * s2 ** (m / 2)
        return ((1 - eta) * w_G if eta <= 1 else 0.0), w_G, eta

    return SimpleNamespace(alpha=alpha, beta=beta, kappa=kappa, R=v["R"], B=v["B"],
                           b_g=v["b_g"], Q0inv=v["Q0inv"], w_G0=float(v["w_G0"]),
                           face_margins=face_margins, w_bar_w_G_eta=w_bar_w_G_eta)
