"""Typed results of the searches, built in one place and carrying their certificates.

Every :class:`SolveResult` is built by :func:`build_results` from the points a search
chose: the measures (37)–(55) are recomputed by the measures graph and the friction
margins by the exact test of :mod:`planner.dynamics.friction` — independently of the
search's closed forms and of the NLP — and the :class:`Certificate` records that check
and, for full searches, the KKT residual of the solver point that confirms the value.

Rules every result obeys (tested): every field agrees with ``status``; a result that is
not feasible carries no measure that looks like a value (``w_G``, ``eta``, ``w_bar``,
``omnidirectional``, ``f_I``, ``f_hat`` are None and ``message`` says why —
``friction_margin`` then holds the best margins reached, negative, as the diagnosis);
:meth:`SolveResult.to_dict` gives numbers or null, never NaN or ∞.

Statuses (:class:`Status`, a ``str`` Enum: it compares equal to, prints as and serializes
as its string): basis search "feasible" | "infeasible"; fixed f̂_I "evaluated" |
"infeasible"; full search "optimal" (a certified solver point confirms the value), "fallback" (no
solver point confirmed it; the best verified candidate), "omnidirectional-unreachable"
(η ≥ 1 on the feasible set: η minimized, w̄_G = 0), "infeasible", "solver-failed"
(feasible starts existed, none verified).  Any method: "under-actuated" — a hand whose
actuation cannot accelerate the object in every direction at this configuration
(:mod:`planner.dynamics.reach`): the internal force keeps friction (verified) and the
measure of the reachable subspace is ``w_G_reachable`` on ``reachable_dim`` dimensions;
``w_G``, ``eta``, ``w_bar`` are None (no full measure exists).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from planner.model.rotations import matrix_rpy
from planner.search.problem import EPS_NORM, ProblemData
from planner.stdio import json_safe

if TYPE_CHECKING:  # imported where gradients are asked for (~50 ms of CasADi graphs)
    from planner.search.sensitivity import Gradient

VERIFY_TOL = 1e-9  # [N] violation of the independent check tolerated in a verified point


class Status(StrEnum):
    """The status of a :class:`SolveResult` (module docstring).  A ``str`` Enum: it
    compares equal to its string, and prints and serializes as it."""

    FEASIBLE = "feasible"
    EVALUATED = "evaluated"
    OPTIMAL = "optimal"
    FALLBACK = "fallback"
    OMNIDIRECTIONAL_UNREACHABLE = "omnidirectional-unreachable"
    INFEASIBLE = "infeasible"
    SOLVER_FAILED = "solver-failed"
    UNDER_ACTUATED = "under-actuated"

    @property
    def feasible(self) -> bool:
        """Whether a result of this status carries a feasible, verified point."""
        return self in FEASIBLE_STATUSES


FEASIBLE_STATUSES = (Status.FEASIBLE, Status.EVALUATED, Status.OPTIMAL, Status.FALLBACK,
                     Status.OMNIDIRECTIONAL_UNREACHABLE)
STATUSES = tuple(Status)


@dataclass(frozen=True, kw_only=True)
class Certificate:
    """What was checked about a result's point.

    verified: the independent check passed — exact friction margins at the effective μ
        ≥ min_margin − 1e-9 N and the norm constraint (45) (for full searches with its
        margin ε);
    max_violation: the largest violation found by that check [N] (0 when none);
    kkt_residual: ‖∇L‖∞ of the certified solver point that confirms the value (full
        search; None otherwise or when no solver point confirmed it).
    """

    verified: bool
    max_violation: float
    kkt_residual: float | None = None


@dataclass(frozen=True, kw_only=True)
class SolveResult:
    """Internal force and measures chosen by a method at one configuration.

    Attributes
    ----------
    status, method: see the module docstring; method is "basis", "full" or "fixed".
    feasible: the status is a feasible one and the certificate verified it.
    f_I: torque-realized internal force [N] (k), the variable of (37)–(45).
    f_I_total: total internal force on the object f_Id = f_I + f_Ig (51) [N].
    f_hat: f̂_I (46) [-] of f_I_total along ``direction``; f_I_max: f_Imax along it [N].
    w_G, eta, w_bar: (43), (53), (54); omnidirectional: η < 1.
    friction_margin: signed margin per contact [N] at the effective μ (≥ 0 feasible).
    joint_angles: θ [rad], spec order; time_s: wall time of the search per configuration.
    object_position [m], object_angle (planar, rad) or object_rpy (spatial, rad), gravity
    [m/s²], direction: the configuration and the basis direction.
    certificate: :class:`Certificate`; solver, iterations, n_starts: full-search diagnostics.
    gradient: full search with ``gradient=True`` and an optimum (status "optimal" or
        "omnidirectional-unreachable"): the :class:`~planner.search.sensitivity.Gradient`
        of the optimal measure with respect to the pose; None otherwise.
    contacts: every finger's contact model ("point", "soft-linear:γ", "soft-elliptic:γ").
    reachable_dim, w_G_reachable: status "under-actuated": the dimension of the object
        accelerations the actuation reaches and w_G on them (:mod:`planner.dynamics.
        reach`); None otherwise.
    internal_dim: hands with a transmission whose torques produce fewer internal forces
        than the contacts have (rank Γ_F < k): that rank — f_I then has this many
        components, in the restricted basis; None otherwise.
    """

    status: Status
    method: str
    feasible: bool
    f_I: np.ndarray | None
    f_I_total: np.ndarray | None
    f_hat: float | None
    f_I_max: float | None
    w_G: float | None
    eta: float | None
    w_bar: float | None
    omnidirectional: bool | None
    friction_margin: np.ndarray
    joint_angles: np.ndarray
    certificate: Certificate
    time_s: float = 0.0
    hand: str = ""
    object_position: list[float] = field(default_factory=list)
    object_angle: float | None = None
    object_rpy: list[float] | None = None
    gravity: list[float] = field(default_factory=list)
    direction: list[float] = field(default_factory=list)
    friction_check: str = "exact"
    friction_safety: float = 0.0
    min_margin: float = 0.0
    objective: str | None = None
    message: str = ""
    solver: str = ""
    iterations: int = 0
    n_starts: int = 0
    gradient: Gradient | None = None  # full search with gradient=True
    contacts: list[str] = field(default_factory=list)
    reachable_dim: int | None = None
    w_G_reachable: float | None = None
    internal_dim: int | None = None

    @classmethod
    def _build(cls, common: dict, fields: dict) -> SolveResult:
        """A result from every field at once (the batch builder's fast path: one
        dictionary update instead of the frozen dataclass's field-by-field __init__)."""
        obj = object.__new__(cls)
        obj.__dict__.update(common)
        obj.__dict__.update(fields)
        if len(obj.__dict__) != len(cls.__dataclass_fields__):  # pragma: no cover
            missing = set(cls.__dataclass_fields__) - set(obj.__dict__)
            raise TypeError(f"SolveResult._build: missing fields {sorted(missing)}")
        return obj

    @property
    def verified(self) -> bool:
        return self.certificate.verified

    @property
    def kkt_residual(self) -> float | None:
        return self.certificate.kkt_residual

    def to_dict(self) -> dict:
        """JSON-ready dict: arrays → lists, numbers or null (never NaN/∞)."""
        d = {name: getattr(self, name) for name in self.__dataclass_fields__
             if name not in ("certificate", "gradient")}
        d["status"] = Status(self.status).value
        d["verified"] = self.certificate.verified
        d["kkt_residual"] = self.certificate.kkt_residual
        d["max_violation"] = self.certificate.max_violation
        if self.object_angle is None:
            d.pop("object_angle")
        if self.object_rpy is None:
            d.pop("object_rpy")
        if self.gradient is not None:
            d["gradient"] = self.gradient.to_dict()
        return json_safe(d)


def build_results(data: ProblemData, F: np.ndarray, statuses: list[Status], method: str, *,
                  directions: np.ndarray | None = None, messages: list[str] | None = None,
                  extras: list[dict] | None = None, friction_check: str = "exact",
                  n_points: int = 360, norm_eps: float = 0.0, time_s: float = 0.0
                  ) -> list[SolveResult]:
    """Results of N configurations at the chosen points F (N, k) (module docstring).

    ``statuses``: what the search concluded; a feasible status whose point fails the
    independent check becomes "solver-failed" (full search) or "infeasible" — a result is
    never reported feasible unverified.  ``directions`` (N, k): the basis direction of f̂_I
    (default: the direction of each total internal force).  ``norm_eps``: the margin ε of
    the norm constraint the point must keep (full search: EPS_NORM).  ``extras``: per
    configuration solver fields (solver, iterations, n_starts, kkt_residual).
    """
    batch, opts = data.batch, data.options
    N, k = len(data), data.structure.k
    F = np.asarray(F, dtype=float).reshape(N, k)
    finite = np.isfinite(F).all(axis=1)
    Fs = np.where(finite[:, None], F, 0.0)
    meas = batch.measures(Fs)
    margins, norm2 = batch.margins_and_norm(Fs, mu=data.mu_eff, check=friction_check,
                                            n_points=n_points)
    viol = np.maximum(0.0, np.max(opts.min_margin - margins, axis=1))
    viol = np.maximum(viol, np.maximum(0.0, norm2 - (1 - norm_eps)))
    verified = finite & (viol <= VERIFY_TOL)
    f_Ig = batch.reduction.f_Ig
    total = Fs + f_Ig
    if directions is None:
        nt = np.linalg.norm(total, axis=1, keepdims=True)
        dirs = np.where(nt > 0, total / np.where(nt > 0, nt, 1.0), batch.default_direction())
    else:
        dirs = np.asarray(directions, dtype=float).reshape(N, k)
    f_max = batch.f_I_max(dirs)
    f_hat = np.einsum("nk,nk->n", total, dirs) / f_max
    # per-configuration values as Python objects, converted once for the whole batch
    spatial = batch.matrices.c == 3
    n = data.structure.n
    f_hat_l, f_max_l = f_hat.tolist(), f_max.tolist()
    wG_l, eta_l, wbar_l = (np.asarray(x).tolist() for x in (meas.w_G, meas.eta, meas.w_bar))
    viol_l, fin_l, ver_l = viol.tolist(), finite.tolist(), verified.tolist()
    grav_l, dirs_l = batch.matrices.a_g.tolist(), dirs.tolist()
    common = {"time_s": time_s, "hand": batch.hand.name, "friction_check": friction_check,
              "friction_safety": opts.friction_safety, "min_margin": opts.min_margin,
              "objective": opts.objective if method == "full" else None, "method": method,
              "gradient": None}
    out = []
    contacts = [str(c) for c in batch.hand.contact_models]
    # every per-row array is a row of one array owned by these results (no per-row copies)
    F_own, total_own = np.array(F), np.array(total)
    marg_own = np.array(margins)
    Q_own = np.array([st.q for st in batch.states])
    pos_l = [st.position.tolist() for st in batch.states]
    for j in range(N):
        st = batch.states[j]
        status = Status(statuses[j])
        msg = messages[j] if messages else ""
        ex = extras[j] if extras else {}
        if status.feasible and not ver_l[j]:
            msg = (f"the chosen point failed the independent check (violation "
                   f"{viol_l[j]:.2e} N); not reported as feasible. " + msg).strip()
            status = Status.SOLVER_FAILED if method == "full" else Status.INFEASIBLE
        feas = status.feasible
        if not feas and not msg:
            msg = "no internal force found that keeps every contact in its friction cone"
        kkt = ex.get("kkt_residual")
        cert = Certificate(verified=bool(ver_l[j]) if feas else False,
                           max_violation=viol_l[j] if fin_l[j] else float("inf"),
                           kkt_residual=float(kkt) if kkt is not None and feas and
                           np.isfinite(kkt) else None)
        row_reach = _reach_fields(batch.reaches[j] if batch.reaches else None,
                                  status, ver_l[j], wG_l[j])
        if row_reach.get("reachable_dim") is not None:
            status, feas = Status.UNDER_ACTUATED, False
            msg = (f"under-actuated: the actuation reaches {row_reach['reachable_dim']} of "
                   f"the object's {batch.matrices.m} acceleration directions here; "
                   "w_G_reachable is the measure on them. " + msg).strip()
        out.append(SolveResult._build(common, {
            **row_reach,
            "status": status, "feasible": feas,
            "f_I": F_own[j] if feas or row_reach.get("reachable_dim") else None,
            "f_I_total": total_own[j] if feas or row_reach.get("reachable_dim") else None,
            "f_hat": f_hat_l[j] if feas else None, "f_I_max": f_max_l[j],
            "w_G": wG_l[j] if feas else None, "eta": eta_l[j] if feas else None,
            "w_bar": wbar_l[j] if feas else None,
            "omnidirectional": (eta_l[j] < 1.0) if feas else None,
            "friction_margin": marg_own[j] if fin_l[j] else np.full(n, -np.inf),
            "joint_angles": Q_own[j], "certificate": cert,
            "object_position": pos_l[j],
            "object_angle": None if spatial else float(st.angle),
            "object_rpy": list(_rpy(st.rotation)) if spatial else None,
            "gravity": grav_l[j], "direction": dirs_l[j], "message": msg,
            "solver": ex.get("solver", ""), "iterations": int(ex.get("iterations", 0)),
            "n_starts": int(ex.get("n_starts", 0)), "contacts": list(contacts)}))
    return out


def _reach_fields(r, status: Status, verified: bool, w_G) -> dict:
    """The reach fields of one result (module docstring): an under-actuated configuration
    whose point is feasible and verified reports its measure only as w_G_reachable."""
    out = {"reachable_dim": None, "w_G_reachable": None,
           "internal_dim": None if r is None or r.k_reached == r.k else r.k_reached}
    if r is not None and not r.accelerates_everywhere and status.feasible and verified:
        out.update(reachable_dim=r.m_reached, w_G_reachable=w_G)
    return out


def _rpy(R) -> tuple[float, float, float]:
    return matrix_rpy(np.asarray(R))


__all__ = ["Certificate", "SolveResult", "Status", "build_results", "EPS_NORM", "VERIFY_TOL",
           "STATUSES", "FEASIBLE_STATUSES"]
