"""The classic grasp metrics of many configurations: one batch-first implementation.

:func:`metrics_batch` takes an analysed :class:`~planner.analysis.GraspBatch` (contacts,
normals and object centre of its grasp states, μ and the contact models of its matrices,
the torque scale of its object), :func:`grasp_metrics` a
:class:`~planner.analysis.GraspAnalysis` — a batch of one — and :func:`contact_metrics`
plain arrays (any model library).  All three run :func:`metrics_of`:

1. the wrench model (:mod:`planner.metrics.wrenches`): generators w_ij of the N-edge
   cones and the scaled grasp map G;
2. σ_min, σ_max and rank of G (batched SVD); isotropy σ_min/σ_max;
3. force closure, exact and linearized, with margins (:mod:`planner.metrics.closure`:
   one block-diagonal SOCP and one LP for the batch);
4. ε_L1 and the volume from the hull of the generators (:mod:`planner.metrics.hulls`);
5. ε_L∞ (:mod:`planner.metrics.minkowski`);
6. optionally the exact-cone limits N → ∞ with certified brackets
   (:mod:`planner.metrics.limits`).
"""

from __future__ import annotations

import time

import numpy as np

from planner.errors import InvalidInputError
from planner.metrics import closure, limits, minkowski
from planner.metrics.hulls import affine_dims, hull
from planner.metrics.result import MetricsBatch
from planner.metrics.wrenches import (
    ContactWrenches,
    contact_wrenches,
    parse_edges,
    parse_torque_scale,
    torque_scale_of,
    wrench_model,
)

RANK_TOL = 1e-9  # σ/σ_max below which the grasp map loses a rank
MODEL_OF = {"segment": "point", "disc": "point", "prism": "soft-linear",
            "ball": "soft-elliptic"}  # unit-set kind → contact model


def _contact_names(cw: ContactWrenches) -> tuple[str, ...]:
    out = []
    for s, g in zip(cw.sets, cw.gamma[0], strict=True):
        kind = MODEL_OF[s.kind]
        out.append(kind if kind == "point" else f"{kind}:{g:g}")
    return tuple(out)


def _ranks(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Singular values (K, min) and numerical ranks (K,) of a batch of matrices."""
    sv = np.linalg.svd(M, compute_uv=False)
    return sv, np.sum(sv > RANK_TOL * np.maximum(sv[:, :1], 1e-300), axis=1)


def grasp_map_measures(cw: ContactWrenches) -> tuple[np.ndarray, ...]:
    """(σ_min, isotropy, rank G, closable, rank [a_i, B_i]) per configuration: σ_min and
    σ_min/σ_max of the scaled grasp map (0 when rank G < m); closable: rank G = m and the
    cones' images [a_i, B_i] span R^m too (the same when μ > 0; frictionless cones are
    rays, whose normal wrenches alone must span)."""
    m = cw.m
    sv, rank = _ranks(cw.G)
    full = rank == m
    smin = np.where(full, sv[:, min(m, sv.shape[1]) - 1], 0.0)
    iso = smin / np.maximum(sv[:, 0], 1e-300)
    Gc = np.concatenate([np.concatenate([cw.a[:, i, :, None], cw.B[:, i, :, :s.dim]], axis=2)
                         for i, s in enumerate(cw.sets)], axis=2)
    _, reach = _ranks(Gc)
    return smin, iso, rank, full & (reach == m), reach


def metrics_of(cw: ContactWrenches, limit: bool = True, linf: bool = True,
               linf_cap: int = minkowski.SUM_CAP) -> MetricsBatch:
    """Every metric of the configurations of a wrench model (module docstring).

    limit: also the exact-cone limits (a few ms to a second per spatial configuration);
    linf: also ε_L∞ (False: None, "not requested"); linf_cap: largest pruned Minkowski sum.
    """
    t0 = time.perf_counter()
    K, m = len(cw), cw.m
    messages: list[list[str]] = [[] for _ in range(K)]
    # 2. the grasp map
    smin, iso, rank, full, reach = grasp_map_measures(cw)
    for k in range(K):
        if rank[k] < m:
            messages[k].append(f"the grasp map has rank {rank[k]} < {m}: not force closure")
        elif reach[k] < m:
            messages[k].append(f"the friction cones' wrenches span only {reach[k]} of {m} "
                               "dimensions: not force closure")
    # 3. force closure
    ex = closure.margins(cw, exact=True)
    li = ex if cw.planar else closure.margins(cw, exact=False)
    fc = np.array(closure.force_closure(ex, full), dtype=object)
    fcl = np.array(closure.force_closure(li, full), dtype=object)
    for k in np.flatnonzero(~ex.solved).tolist():
        messages[k].append(f"force closure: the SOCP failed ({ex.status[k]})")
    for k in np.flatnonzero(~li.solved & ex.solved).tolist():
        messages[k].append(f"linearized force closure: the LP failed ({li.status[k]})")
    # 4. ε_L1 and the volume
    W = cw.generators()
    eps1 = np.full(K, np.nan)
    vol = np.full(K, np.nan)
    facets = np.full(K, -1, dtype=int)
    hulls = []
    dims = affine_dims(W)
    for k in range(K):
        h = hull(W[k], int(dims[k]))
        hulls.append(h)
        if h.status == "failed":
            messages[k].append(f"ε_L1 and volume: {h.message}")
            continue
        eps1[k], vol[k] = h.epsilon(), h.volume
        if h.status == "flat":
            messages[k].append(f"L1 grasp wrench space: {h.message}")
        else:
            facets[k] = h.n_facets
    # 5. ε_L∞
    epsi = np.full(K, np.nan)
    linf_res = minkowski.epsilon_linf(cw, linf_cap) if linf else \
        [minkowski.LinfResult(None, "not requested")] * K
    for k, r in enumerate(linf_res):
        if r.value is not None:
            epsi[k] = r.value
        else:
            messages[k].append(r.message or "ε_L∞ not requested")
    # 6. the exact-cone limits
    l1_lim: list = [None] * K
    linf_lim: list = [None] * K
    if limit:
        for k in range(K):
            if hulls[k].status == "flat":  # the exact sets span the same affine hull
                l1_lim[k] = limits.Limit(0.0, 0.0, 0.0, True, "exact: the wrench set is flat "
                                         "for any cone (the same affine hull)")
            elif np.isfinite(eps1[k]):
                l1_lim[k] = limits.l1_limit(cw, k, float(eps1[k]), hulls[k].normals)
            r = linf_res[k]
            if r.value is None:
                continue
            if cw.planar or r.method == "flat":
                linf_lim[k] = limits.Limit(r.value, r.value, r.value, True,
                                           "exact: planar cones are their two edges"
                                           if cw.planar else "exact: the sum is flat "
                                           "for any cone (rank of the stacked B_i < m)")
            elif r.method == "product":
                linf_lim[k] = limits.linf_product(*minkowski.product_limit(cw, k, r.value))
            else:
                linf_lim[k] = limits.linf_bracket(cw, k, r.value, r.normals)
    # certificates in world coordinates
    start, _ = _starts(cw)
    d = 2 if cw.planar else 3
    forces = np.nan_to_num(ex.forces)
    f_world = np.zeros((K, cw.n_contacts, d))
    moment = np.zeros((K, cw.n_contacts))
    for i, s in enumerate(cw.sets):
        fn = forces[:, start[i]]
        v = forces[:, start[i] + 1:start[i] + 1 + s.dim]
        w = cw.a[:, i] * fn[:, None] + np.einsum("kmd,kd->km", cw.B[:, i, :, :s.dim], v)
        f_world[:, i] = w[:, :d]
        if s.kind in ("prism", "ball"):
            moment[:, i] = cw.gamma[:, i] * v[:, 2]
    return MetricsBatch(
        force_closure=fc, force_closure_linearized=fcl, epsilon_l1=eps1, epsilon_linf=epsi,
        volume=vol, sigma_min=smin, isotropy=iso, torque_scale=cw.torque_scale.copy(),
        edges=cw.edges, margin=ex.margin, margin_linearized=li.margin,
        internal_force=f_world, internal_moment=moment, residual=ex.residual, rank=rank,
        epsilon_l1_limit=tuple(l1_lim), epsilon_linf_limit=tuple(linf_lim),
        hull_facets=facets, contacts=_contact_names(cw),
        messages=tuple("; ".join(x) for x in messages), time_s=time.perf_counter() - t0)


def _starts(cw: ContactWrenches) -> tuple[list[int], int]:
    start, j = [], 0
    for s in cw.sets:
        start.append(j)
        j += 1 + s.dim
    return start, j


def contact_metrics(points, normals, centre, mu, torque_scale, codes=None, gamma=None,
                    edges: int = 8, limit: bool = True, linf: bool = True) -> MetricsBatch:
    """The metrics of contacts given as arrays (see
    :func:`planner.metrics.wrenches.contact_wrenches` for the arguments)."""
    return metrics_of(contact_wrenches(points, normals, centre, mu, torque_scale, codes,
                                       gamma, edges), limit=limit, linf=linf)


def batch_wrenches(batch, edges: int = 8, torque_scale=None) -> ContactWrenches:
    """The wrench model of an analysed :class:`~planner.analysis.GraspBatch`: contacts,
    normals and centre of its states, μ, contact models and γ of its matrices; the torque
    scale of its object unless given [m]."""
    if len(batch) == 0:
        raise InvalidInputError("the batch has no configuration to evaluate")
    edges_n = parse_edges(edges)  # checked for planar hands too (their N is 2)
    rho = torque_scale_of(batch.hand) if torque_scale is None else \
        parse_torque_scale(torque_scale)
    gm = batch.matrices
    K = len(batch)
    P = np.stack([s.contacts for s in batch.states])
    Nn = np.stack([s.normals for s in batch.states])
    Nn = Nn / np.linalg.norm(Nn, axis=-1, keepdims=True)
    C = np.stack([s.position for s in batch.states])
    n = P.shape[1]
    codes = np.asarray(gm.codes, dtype=int) if gm.codes is not None else np.zeros(n, int)
    g = np.broadcast_to(np.asarray(gm.gammas, dtype=float), (K, n)).copy() if gm.soft else \
        np.zeros((K, n))
    planar = P.shape[-1] == 2
    return wrench_model(P, Nn, C.astype(float), np.broadcast_to(np.asarray(gm.mu, float), (K,)),
                        np.full(K, float(rho)), codes, g, 2 if planar else edges_n)


def metrics_batch(batch, edges: int = 8, torque_scale=None, limit: bool = True,
                  linf: bool = True) -> MetricsBatch:
    """The metrics of every configuration of a :class:`~planner.analysis.GraspBatch`
    (``edges``: N per contact, spatial; ``torque_scale``: ρ [m], default the object's
    largest radius; ``limit``: the exact-cone limits; ``linf``: ε_L∞)."""
    return metrics_of(batch_wrenches(batch, edges, torque_scale), limit=limit, linf=linf)


def epsilon_l1(batch, edges: int = 8, torque_scale=None) -> np.ndarray:
    """ε_L1 alone of every configuration of a :class:`~planner.analysis.GraspBatch`
    (arguments as :func:`metrics_batch`): (K,) — 0 where the origin is not strictly
    inside the hull or the wrenches are flat, NaN where Qhull could not build it
    (:func:`metrics_batch` says why).  Without the other metrics and without the volume:
    the quick ranking of many grasps.  The same value as ``metrics_batch(…).epsilon_l1``
    except where Qhull's first hull passes every facet test but has no volume (nearly
    flat wrenches): ``metrics_batch`` rebuilds that one with "Qx", this keeps it."""
    W = batch_wrenches(batch, edges, torque_scale).generators()
    dims = affine_dims(W)
    out = np.full(len(W), np.nan)
    for k in range(len(W)):
        e = hull(W[k], int(dims[k]), volume=False).epsilon()
        if e is not None:
            out[k] = e
    return out


def grasp_metrics(ga, edges: int = 8, torque_scale=None, limit: bool = True,
                  linf: bool = True):
    """The metrics of one :class:`~planner.analysis.GraspAnalysis` (a batch of one):
    a :class:`~planner.metrics.result.GraspMetrics`."""
    return metrics_batch(ga.batch, edges, torque_scale, limit, linf).at(0)
