"""Problem data of the searches: one parameter table, the effective μ, closed forms.

A search problem is fixed by the *structure* of a hand (m object coordinates, k
internal-force components, n contacts of c force components, n_q joints) and by the
options (objective, friction safety, minimum margin).  Everything that depends on the
configuration enters the NLP of the full search (:mod:`planner.search.nlp`) as a parameter
vector p.  :func:`param_table` is the one name → shape table of p: it packs the numeric
values (:meth:`ParamTable.pack`) and unpacks both the numeric (:meth:`ParamTable.unpack`)
and the symbolic vector (:meth:`ParamTable.symbols`), so the two sides cannot disagree.

Entries (per configuration; P = Γ_F⁺, N = I − Γ_F⁺Γ_F, S_i = (H_F W_τ N W_τ H_Fᵀ)_ii):

* R = (Γ_F Γ_Fᵀ)⁻¹: ‖Γ_F⁺ f_I‖² = f_Iᵀ R f_I, s² = 1 − f_Iᵀ R f_I              (38), (45)
* B = Γ_B P, b_g, Q0inv = (Γ_B N Γ_Bᵀ)⁻¹, w_G0: b = b_g + B f_I, η = bᵀQ0inv b / s²,
  w_G = s^m w_G0                                                           (43), (50)–(53)
* planar friction, two exact faces per contact (unit inward a_j of the cone edges for
  the effective μ): the margin (44) g_j = α_j + β_jᵀ f_I − κ_j s with α_j = a_jᵀ f_Cg,i − δ,
  β_j = P ᵀ(H_F W_τ)_iᵀ a_j, κ_j = (a_jᵀ S_i a_j)^½ (δ: the minimum margin).
* spatial friction, exact (the semi-infinite form of docs/method.md): with the ellipsoid centre
  c_i(f) = c0_i + Cf_i f (f_Cg,i shifted by −δ' n_i, δ' = δ √(1+μ²)/μ, so that the margin is
  ≥ δ), its Gram matrix s² G0_i, the normal n_i, a tangent basis (t1, t2) and μ_eff, all
  scaled by σ_i = √tr S_i + ‖c0_i‖ (forces in units of σ_i): E_i ⊂ K_i iff
  h_i(φ; f) = [a(φ)ᵀc_i(f) − s (a(φ)ᵀG0_i a(φ))^½]/√(1+μ²) ≥ 0 for every tangent angle φ,
  a(φ) = μ n − cos φ t1 − sin φ t2.  ``phi0`` holds start angles of the N_BRANCHES lowest
  local minima of h_i (the tangency points); the NLP tracks each (local reduction,
  :mod:`planner.search.nlp`).

* soft-finger contacts (:mod:`planner.model.contacts`; forces in the padded (n, 4) layout
  of :mod:`planner.dynamics.friction`): every point and soft-linear contact keeps the
  tracked tangency rows of its force part; the exact planes of the soft models — the two
  torsional planes γ f_n ∓ m ≥ 0 of a soft-linear contact, the apex plane y₀ ≥ 0 of a
  soft-elliptic one — are face rows α + βᵀf − κ s ≥ 0 like the planar edges (``alpha``,
  ``beta``, ``kappa``, σ units); each soft-elliptic contact adds the S-lemma row of
  :func:`planner.dynamics.friction.elliptic_translation` in the Lorentz coordinates of its
  cone, with its multiplier λ = s² λ̃ a variable of the NLP:
  ψ(λ̃; f) = ĉᵀJĉ − s² λ̃ − Σ_j (w0 + W1 f)_j² / (ν0_j + λ̃) ≥ 0, λ̃ ≥ e_lb = max(0, −ν0_min)
  (ĉ = ``e_c0`` + ``e_Cf`` f, J = diag(1, −1, −1, −1); ν0 and the rows of VᵀL̂0ᵀJ that make
  ``e_w0``, ``e_W1`` from the eigenpairs of L̂0ᵀJL̂0, L̂0 = Ĝ0^½, computed here in numpy;
  ``e_nu`` holds ν̂ = ν0 + e_lb, so that the NLP's λ̂ = λ̃ − e_lb ≥ 0 has its pole at 0).
  E ⊂ K iff some λ̃ does it (the S-lemma is exact), so the feasible f_I are exactly the
  projection of the lifted set.  For the polish in the tangency form (:func:`planner.
  search.nlp.nlp`) the same cone in the semi-infinite form: h(w; f) = μ/√(1+μ²)
  [a(w)ᵀĉ − s (a(w)ᵀĜ0 a(w))^½] ≥ 0 for every unit w, a(w) = (1, −w), Ĝ0 = ``e_G0``;
  ``e_chart`` holds per tracked branch a start direction w0 (a local minimum of h,
  :meth:`ProblemData.with_angles`) and its tangent basis (e1, e2).  The point entries are
  the ones of the force rows (the same graph, :func:`data_function`).

The effective friction coefficient μ_eff = μ (1 − safety) is applied here, once.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from functools import cache, cached_property

import casadi as ca
import numpy as np

from planner.dynamics import friction
from planner.kernels import BatchFunction, address, function_address, prefetch
from planner.options import SearchOptions
from planner.search.checks import checks_library, face_margins, point_measures
from planner.search.lines import lines_library
from planner.search.solvers.ipm import loop_library

EPS_NORM = 1e-6  # ε of the norm constraint ‖Γ_F⁺ f_I‖² ≤ 1 − ε
N_BRANCHES = 2  # tracked local minima (tangency points) per spatial contact


@dataclass(frozen=True, kw_only=True)
class Structure:
    """Dimensions of a problem: m object coordinates, k internal-force components,
    n contacts, c force components per contact (2 planar, 3 spatial; 4 — the padded
    layout — with soft-finger contacts), nq normalized inputs τ̂ (one per joint, or per
    actuator with a transmission); ``soft``: the contact model codes
    (0 point, 1 soft-linear, 2 soft-elliptic) when some contact is soft, else ();
    ``transmission``: the hand drives its joints through a transmission (couplings,
    tendons; the interior-point method starts at a larger barrier parameter there,
    :data:`planner.search.solvers.ipm.MU0_TRANSMISSION`)."""

    m: int
    k: int
    n: int
    c: int
    nq: int
    soft: tuple[int, ...] = ()
    transmission: bool = False

    @property
    def spatial(self) -> bool:
        return self.c >= 3

    @property
    def tag(self) -> str:
        base = f"m{self.m}k{self.k}n{self.n}c{self.c}q{self.nq}"
        return base + (f"s{''.join(map(str, self.soft))}" if self.soft else "")

    @property
    def point(self) -> Structure:
        """The structure of the force rows alone (c = 3, no soft models)."""
        return Structure(m=self.m, k=self.k, n=self.n, c=3, nq=self.nq,
                         transmission=self.transmission) if self.soft else self

    @property
    def n_linear(self) -> int:
        return sum(c == 1 for c in self.soft)

    @property
    def n_elliptic(self) -> int:
        return sum(c == 2 for c in self.soft)

    @property
    def n_faces(self) -> int:
        """Soft face rows: two torsional planes per soft-linear contact, the apex plane of
        each soft-elliptic one."""
        return 2 * self.n_linear + self.n_elliptic

    @classmethod
    def of(cls, batch) -> Structure:
        """The structure of a batch; m is the dimension the measures are taken on (the
        reachable subspace of an under-actuated configuration, :mod:`planner.dynamics.
        reach`) and nq the number of normalized inputs (the columns of Γ_B)."""
        gm = batch.matrices
        m = batch.reduction.Gamma_B.shape[-2]
        tr = batch.hand.transmission is not None
        if gm.soft:
            return cls(m=m, k=gm.k, n=gm.n_contacts, c=4, nq=gm.n_u,
                       soft=tuple(int(x) for x in gm.codes), transmission=tr)
        return cls(m=m, k=gm.k, n=gm.n_contacts, c=gm.c, nq=gm.n_u, transmission=tr)


class ParamTable:
    """Ordered name → shape table of the parameter vector (module docstring).

    Shapes are () scalars, (r,) vectors, (r, c) matrices or (b, r, c) stacks of b
    matrices; matrices are stored column-major (CasADi's order).
    """

    def __init__(self, entries: tuple[tuple[str, tuple[int, ...]], ...]):
        self.entries = entries
        self.shapes = dict(entries)
        self.offsets: dict[str, tuple[int, int]] = {}
        i = 0
        for name, shape in entries:
            size = math.prod(shape)
            self.offsets[name] = (i, i + size)
            i += size
        self.size = i

    @staticmethod
    def _columns(a, shape: tuple[int, ...]) -> np.ndarray:
        """One entry's values ``(N, *shape)`` as its columns of P (N, size)."""
        a = np.asarray(a, dtype=float)
        if len(shape) >= 2:
            a = a.swapaxes(-1, -2)  # column-major per matrix
        return a.reshape(a.shape[0], math.prod(shape))

    def pack(self, values: Mapping[str, np.ndarray]) -> np.ndarray:
        """Numeric values (each ``(N, *shape)``) → P (N, size)."""
        return np.concatenate([self._columns(values[name], shape)
                               for name, shape in self.entries], axis=1)

    def replace(self, P: np.ndarray, values: Mapping[str, np.ndarray]) -> np.ndarray:
        """A copy of P (N, size) with the entries in ``values`` set to them (the same rows
        as :meth:`pack` of all values would give)."""
        out = np.array(P, dtype=float)
        for name, a in values.items():
            lo, hi = self.offsets[name]
            out[:, lo:hi] = self._columns(a, self.shapes[name])
        return out

    def unpack(self, P: np.ndarray) -> dict[str, np.ndarray]:
        """P (N, size) → numeric values (each ``(N, *shape)``)."""
        out = {}
        n = P.shape[0]
        for name, shape in self.entries:
            lo, hi = self.offsets[name]
            a = P[:, lo:hi]
            if len(shape) >= 2:
                a = np.swapaxes(a.reshape((n,) + shape[:-2] + (shape[-1], shape[-2])), -1, -2)
            else:
                a = a.reshape((n,) + shape)
            out[name] = a
        return out

    def symbols(self, p: ca.SX) -> dict:
        """Symbolic p → SX blocks (scalars, columns, matrices; lists of matrices for stacks)."""
        out: dict = {}
        for name, shape in self.entries:
            lo, hi = self.offsets[name]
            block = p[lo:hi]
            if not shape:
                out[name] = block
            elif len(shape) == 1:
                out[name] = block
            elif len(shape) == 2:
                out[name] = ca.reshape(block, shape[0], shape[1])
            else:
                b, r, c = shape
                out[name] = [ca.reshape(block[j * r * c:(j + 1) * r * c], r, c) for j in range(b)]
        return out


def quadratic_form(F: np.ndarray, M: np.ndarray) -> np.ndarray:
    """fᵀ M_n f for every f of F (N, ..., k) with its configuration's M (N, k, k) →
    (N, ...) (batched matrix products: several times faster than one einsum)."""
    N, k = F.shape[0], F.shape[-1]
    G = F.reshape(N, math.prod(F.shape[1:-1]), k)  # explicit: N may be 0
    return np.einsum("nti,nti->nt", G @ M, G).reshape(F.shape[:-1])


@cache
def param_table(st: Structure) -> ParamTable:
    """The parameter table of a structure (module docstring)."""
    m, k, n = st.m, st.k, st.n
    common = (("R", (k, k)), ("B", (m, k)), ("b_g", (m,)), ("Q0inv", (m, m)), ("w_G0", ()))
    if not st.spatial:
        return ParamTable(common + (("alpha", (2 * n,)), ("beta", (2 * n, k)),
                                    ("kappa", (2 * n,))))
    point = (("c0", (n, 3)), ("Cf", (n, 3, k)), ("G0", (n, 3, 3)), ("nrm", (n, 3)),
             ("t1", (n, 3)), ("t2", (n, 3)), ("mu", (n,)), ("phi0", (n, N_BRANCHES)))
    if not st.soft:
        return ParamTable(common + point)
    nf, ne = st.n_faces, st.n_elliptic
    soft: tuple = ()
    if nf:
        soft += (("alpha", (nf,)), ("beta", (nf, k)), ("kappa", (nf,)))
    if ne:
        soft += (("e_c0", (ne, 4)), ("e_Cf", (ne, 4, k)), ("e_w0", (ne, 4)),
                 ("e_W1", (ne, 4, k)), ("e_nu", (ne, 4)), ("e_lb", (ne,)), ("e_G0", (ne, 4, 4)),
                 ("e_chart", (ne * N_BRANCHES, 3, 3)))
    return ParamTable(common + point + soft)


def contact_blocks(S: np.ndarray, n: int, c: int) -> np.ndarray:
    """Diagonal c × c blocks of (N, c n, c n) matrices → (N, n, c, c)."""
    N = S.shape[0]
    B = S.reshape(N, n, c, n, c)
    idx = np.arange(n)
    return B[:, idx, :, idx, :].transpose(1, 0, 2, 3)  # the contact axis first, then N


def face_coefficients(c0, Cf, S, faces) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed-form margins of polyhedral cone faces: α, β, κ with
    margin_j(f) = α_j + β_jᵀ f − κ_j s (shapes (N, n·d), (N, n·d, k), (N, n·d)).

    c0 (N, n, c) the ellipsoid centres at f = 0, Cf (N, n, c, k) the centre maps
    (H_F W_τ Γ_F⁺)_i, S (N, n, c, c) the Gram matrices at s = 1, faces (N, n, d, c) unit
    inward face normals.
    """
    N, n, d, c = faces.shape
    alpha = np.einsum("nidc,nic->nid", faces, c0)
    beta = np.einsum("nidc,nick->nidk", faces, Cf)
    kappa = np.sqrt(np.maximum(np.einsum("nidc,nice,nide->nid", faces, S, faces), 0.0))
    k = Cf.shape[-1]
    return alpha.reshape(N, n * d), beta.reshape(N, n * d, k), kappa.reshape(N, n * d)


DATA_INPUTS = ("Gamma_B", "P", "N", "b_g", "f_Cg", "HFW", "normals", "mu", "delta", "axis")


@cache
def data_function(st: Structure) -> ca.Function:
    """The parameter entries as a CasADi graph of the reduction (module docstring).

    Inputs (one configuration): Γ_B (m × n_q), the projectors P = Γ_F⁺ (n_q × k) and
    N = I − Γ_F⁺Γ_F (given, so that the numbers come from the SVD of Γ_F — backward stable —
    while the sensitivities compose this graph with P(Γ_F) = Γ_Fᵀ(Γ_FΓ_Fᵀ)⁻¹), b_g (m), f_Cg
    (c n), H_F W_τ (c n × n_q), the normals (n × c), μ_eff (n), the minimum margin δ, and for
    spatial hands the axis (n × 3) whose cross product with n_i gives the tangent t₁ (a
    piecewise constant choice, so t₁ is smooth in n_i).  Outputs: the table's entries (the
    stacks (n, r, c) as (n r × c) matrices; ``phi0`` is not an output) and, spatial, σ (n).
    Evaluated compiled for the numbers (:class:`ProblemData`) and differentiated by CasADi
    for the sensitivities (:mod:`planner.search.sensitivity`): one implementation of both.
    """
    if st.soft:
        raise ValueError("data_function takes the point structure of the force rows "
                         "(Structure.point); soft-finger entries are computed numerically")
    m, k, n, c, nq = st.m, st.k, st.n, st.c, st.nq
    GB = ca.SX.sym("Gamma_B", m, nq)
    P = ca.SX.sym("P", nq, k)
    Nm = ca.SX.sym("N", nq, nq)
    b_g = ca.SX.sym("b_g", m)
    f_Cg = ca.SX.sym("f_Cg", c * n)
    HFW = ca.SX.sym("HFW", c * n, nq)
    nrm = ca.SX.sym("normals", n, c)
    mu = ca.SX.sym("mu", n)
    delta = ca.SX.sym("delta")
    axis = ca.SX.sym("axis", n, 3)
    R = P.T @ P  # (Γ_F Γ_Fᵀ)⁻¹ = Γ_F⁺ᵀ Γ_F⁺
    Q0 = GB @ Nm @ GB.T
    Q0inv = ca.solve(Q0, ca.SX.eye(m))
    outs = {"R": R, "B": GB @ P, "b_g": b_g, "Q0inv": 0.5 * (Q0inv + Q0inv.T),
            "w_G0": ca.sqrt(ca.fmax(ca.det(Q0), 0))}
    names_extra = []
    if not st.spatial:
        alpha, beta, kappa = [], [], []
        for i in range(n):
            Hi = HFW[c * i:c * i + c, :]
            Si = Hi @ Nm @ Hi.T
            ni = nrm[i, :].T
            ti = ca.vertcat(-ni[1], ni[0])
            for sgn in (-1, 1):  # the order of planner.dynamics.friction.cone_edge_normals
                a = (mu[i] * ni + sgn * ti) / ca.sqrt(1 + mu[i] ** 2)
                alpha.append(ca.dot(a, f_Cg[c * i:c * i + c]) - delta)
                beta.append(a.T @ Hi @ P)
                kappa.append(ca.sqrt(ca.fmax(ca.dot(a, Si @ a), 0)))
        outs.update(alpha=ca.vertcat(*alpha), beta=ca.vertcat(*beta),
                    kappa=ca.vertcat(*kappa))
    else:
        c0s, Cfs, G0s, t1s, t2s, sig = [], [], [], [], [], []
        for i in range(n):
            Hi = HFW[3 * i:3 * i + 3, :]
            Si = Hi @ Nm @ Hi.T
            ni = nrm[i, :].T
            shift = delta * ca.sqrt(1 + mu[i] ** 2) / mu[i]
            c0 = f_Cg[3 * i:3 * i + 3] - shift * ni
            # smooth at c0 = 0 (no gravity, δ = 0): ‖c0‖ as √(c0ᵀc0 + 10⁻³⁰⁰)
            sigma = ca.sqrt(ca.fmax(ca.trace(Si), 0)) + ca.sqrt(ca.dot(c0, c0) + 1e-300)
            t1 = ca.cross(ni, axis[i, :].T)
            t1 = t1 / ca.norm_2(t1)
            c0s.append((c0 / sigma).T)
            Cfs.append(Hi @ P / sigma)
            G0s.append(Si / sigma**2)
            t1s.append(t1.T)
            t2s.append(ca.cross(ni, t1).T)
            sig.append(sigma)
        outs.update(c0=ca.vertcat(*c0s), Cf=ca.vertcat(*Cfs), G0=ca.vertcat(*G0s), nrm=nrm,
                    t1=ca.vertcat(*t1s), t2=ca.vertcat(*t2s), mu=mu)
        outs["sigma"] = ca.vertcat(*sig)
        names_extra = ["sigma"]
    names = [name for name, _ in param_table(st).entries if name in outs] + names_extra
    return ca.Function(f"problem_data_{st.tag}",
                       [GB, P, Nm, b_g, f_Cg, HFW, nrm, mu, delta, axis],
                       [outs[nm] for nm in names], [f"in_{nm}" for nm in DATA_INPUTS], names)


@cache
def _data_kernel(st: Structure) -> BatchFunction:
    f = data_function(st)
    vec = [nm for nm in f.name_out() if nm in ("b_g", "alpha", "kappa", "mu", "sigma")]
    return BatchFunction(f, vectors=tuple(vec), scalars=("w_G0",))


@cache
def _data_names(st: Structure) -> tuple[str, ...]:
    """The output names of :func:`data_function`."""
    return tuple(data_function(st).name_out())


def _charts(ch: np.ndarray, Gh: np.ndarray) -> np.ndarray:
    """Charts (N, ne·N_BRANCHES, 3, 3) — columns w0, e1, e2 — at the N_BRANCHES lowest
    tangency points of soft-elliptic ellipsoids (ĉ (N, ne, 4), Ĝ (N, ne, 4, 4))."""
    W = friction.lorentz_tangent_directions(ch, Gh, N_BRANCHES)  # (N, ne, B, 3)
    e1, e2 = friction.tangent_basis(W)
    C = np.stack([W, e1, e2], axis=-1)  # (N, ne, B, 3, 3)
    return C.reshape((C.shape[0], -1, 3, 3))


def tangent_axes(normals: np.ndarray) -> np.ndarray:
    """The axis of :func:`planner.dynamics.friction.tangent_basis` per normal (..., 3)."""
    return np.eye(3)[np.argmin(np.abs(np.asarray(normals, dtype=float)), axis=-1)]


class _TakenRows(Mapping[str, np.ndarray]):
    """The rows ``idx`` of every array of a name → array mapping, each taken when it is
    first read (a search reads few of them on most of its sub-batches).  A view: the
    source must not be written after a take (no caller does; writers build new data)."""

    def __init__(self, source: Mapping[str, np.ndarray], idx: np.ndarray):
        self._source, self._idx = source, idx
        self._got: dict[str, np.ndarray] = {}

    def __getitem__(self, key: str) -> np.ndarray:
        got = self._got.get(key)
        if got is None:
            got = self._got[key] = self._source[key][self._idx]
        return got

    def __iter__(self) -> Iterator[str]:
        return iter(self._source)

    def __len__(self) -> int:
        return len(self._source)


class _Overlay(Mapping[str, np.ndarray]):
    """The entries of ``new`` over those of ``base`` (neither copied: taken rows of ``base``
    stay untaken until they are read)."""

    def __init__(self, new: dict[str, np.ndarray], base: Mapping[str, np.ndarray]):
        self._new, self._base = new, base

    def __getitem__(self, key: str) -> np.ndarray:
        got = self._new.get(key)
        return self._base[key] if got is None else got

    def __iter__(self) -> Iterator[str]:
        return iter({**dict.fromkeys(self._base), **dict.fromkeys(self._new)})

    def __len__(self) -> int:
        return len(self._base.keys() | self._new.keys())


@cache
def _pass_functions() -> tuple[int, int, int] | None:
    """The addresses of the C functions a pass's checks call (:meth:`ProblemData.pass_io`):
    cone.c's tangent angles and exact test at points, checks.c's KKT certificate; None
    without those libraries."""
    cone, chk = friction.cone_library(), checks_library()
    if cone is None or chk is None:
        return None
    return (function_address(cone.dmgrasp_point_angles),
            function_address(cone.dmgrasp_point_margins),
            function_address(chk.dmgrasp_kkt_residual))


class ProblemData:
    """Numeric problem data of a batch of configurations for given search options.

    Owns the packed parameter rows ``params`` (N, n_p) of the NLP (one per configuration,
    :func:`param_table`), the effective friction coefficient ``mu_eff`` (N,) and the closed
    forms the searches use between solver calls; N = ``len(data)`` configurations.  The
    projectors of the closed forms are :attr:`Gamma_F_pinv` (P = Γ_F⁺) and
    :attr:`null_projector` (N = I − Γ_F⁺Γ_F).
    """

    def __init__(self, batch, options: SearchOptions):
        self._batch, self._idx = batch, None
        # the data these were taken from (themselves here) and which of its rows they are
        # (None: all, in order): the compiled cone tests read the source's closed forms
        self._source: ProblemData = self
        self._rows: np.ndarray | None = None
        self.options = options
        # polyhedral_faces by (inner, n_dirs)
        self._faces: dict[tuple[bool, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._tangents: tuple[np.ndarray, np.ndarray] | None = None  # (t₁, t₂) of the faces
        self.structure = st = Structure.of(batch)
        # the C of the loops the searches run (compiled side by side, once per machine)
        prefetch(lines_library, loop_library, checks_library,
                 *((friction.cone_library, friction.check_library) if st.spatial else ()))
        self.table = param_table(st)
        gm, red = batch.matrices, batch.reduction
        self.mu_eff = np.asarray(gm.mu, dtype=float) * (1.0 - options.friction_safety)
        T = lambda A: np.swapaxes(A, -1, -2)  # noqa: E731
        pinv, null = batch.projections  # P = Γ_F⁺ and N = I − Γ_F⁺Γ_F, from the SVD
        n, c = st.n, st.c
        f_Cg, HFW = red.f_Cg, red.HFW
        if st.soft:  # the padded (n, 4) layout of the friction tests
            idx = gm.row_index
            f_Cg = friction.pad_contact_rows(f_Cg, idx, axis=-1)
            HFW = friction.pad_contact_rows(HFW, idx, axis=-2)
        arrays = {  # per-configuration closed-form inputs, sliced by take()
            "f_Cg": f_Cg.reshape(len(batch), n, c),
            "grams": np.ascontiguousarray(contact_blocks(HFW @ null @ T(HFW), n, c)),
            "centre_maps": (HFW @ pinv).reshape(len(batch), n, c, st.k),
            "normals": gm.normals, "HFW": HFW, "Gamma_F_pinv": pinv, "null_projector": null,
            "mu_eff": self.mu_eff}
        if st.soft:
            arrays["gamma"] = np.broadcast_to(gm.gammas, (len(batch), n))
        # (dicts here; take() and with_angles() read through views of them)
        self.arrays: Mapping[str, np.ndarray] = arrays
        n_cfg = len(batch)
        axis = tangent_axes(gm.normals) if st.spatial else np.zeros((n_cfg, n, 3))
        sp = st.point
        if st.soft:  # the point entries from the force rows
            force = gm.row_index[:, :3].reshape(-1)
            f_Cg, HFW = red.f_Cg[:, force], red.HFW[:, force]
        else:
            f_Cg, HFW = red.f_Cg, red.HFW
        outs = _data_kernel(sp)(red.Gamma_B, pinv, null, red.b_g, f_Cg, HFW,
                                gm.normals, np.broadcast_to(self.mu_eff[:, None], (n_cfg, n)),
                                np.full(n_cfg, options.min_margin), axis)
        vals = dict(zip(_data_names(sp), outs, strict=True))
        if st.spatial:
            self.sigma = vals.pop("sigma")
            for name, shape in (("Cf", (n, 3, st.k)), ("G0", (n, 3, 3))):
                vals[name] = vals[name].reshape((n_cfg,) + shape)
            vals["phi0"] = np.zeros((n_cfg, n, N_BRANCHES))
        if st.soft:
            vals.update(self._soft_values(gm))
        self.values: Mapping[str, np.ndarray] = vals
        self.params = self.table.pack(vals)

    def _soft_values(self, gm) -> dict[str, np.ndarray]:
        """The soft-finger entries of the parameter table (module docstring), σ units,
        and the bounds e_lb of the S-lemma multipliers."""
        st, a, opts = self.structure, self.arrays, self.options
        n = st.n
        codes = np.array(st.soft)
        mu = self.mu_eff[:, None] * np.ones((1, n))
        gam = a["gamma"]
        nrm = a["normals"]
        shift = opts.min_margin * np.sqrt(1 + mu**2) / mu  # the δ' of the point rows
        c0 = a["f_Cg"].copy()
        c0[..., :3] -= shift[..., None] * nrm
        sig = self.sigma[..., None]
        c0, Cf, G0 = c0 / sig, a["centre_maps"] / sig[..., None], \
            a["grams"] / (sig**2)[..., None]
        scale = mu / np.sqrt(1 + mu**2)
        alpha, beta, kappa = [], [], []
        out: dict[str, list] = {key: [] for key in ("e_c0", "e_Cf", "e_w0", "e_W1", "e_nu",
                                                    "e_lb", "e_G0")}
        for i in np.flatnonzero(codes == friction.SOFT_LINEAR):
            for sgn in (-1.0, 1.0):
                av = np.concatenate([nrm[:, i], (sgn / gam[:, i])[:, None]], -1) * \
                    scale[:, i, None]
                alpha.append(np.einsum("nj,nj->n", av, c0[:, i]))
                beta.append(np.einsum("nj,njk->nk", av, Cf[:, i]))
                kappa.append(np.sqrt(np.maximum(np.einsum("ni,nij,nj->n", av, G0[:, i], av),
                                                0.0)))
        for i in np.flatnonzero(codes == friction.SOFT_ELLIPTIC):
            M = friction.lorentz_frame(nrm[:, i], mu[:, i], gam[:, i])
            ch = np.einsum("nij,nj->ni", M, c0[:, i])
            Ch = np.einsum("nij,njk->nik", M, Cf[:, i])
            Gh = np.einsum("nij,njk,nlk->nil", M, G0[:, i], M)
            out["e_G0"].append(Gh)
            Lh = friction.sym_sqrt(Gh)
            nu, V = np.linalg.eigh(np.einsum("nji,j,njk->nik", Lh, friction.J_LORENTZ, Lh))
            Mw = np.einsum("nji,nkj,k->nik", V, Lh, friction.J_LORENTZ)  # Vᵀ L̂ᵀ J
            alpha.append(ch[:, 0] * scale[:, i])  # the apex plane y₀ ≥ 0
            beta.append(Ch[:, 0] * scale[:, i, None])
            kappa.append(np.linalg.norm(Lh[:, 0], axis=-1) * scale[:, i])
            out["e_c0"].append(ch)
            out["e_Cf"].append(Ch)
            out["e_w0"].append(np.einsum("nij,nj->ni", Mw, ch))
            out["e_W1"].append(Mw @ Ch)
            lb = np.maximum(0.0, -nu[:, 0])
            out["e_nu"].append(nu + lb[:, None])  # ν̂ = ν0 + e_lb ≥ 0: the pole at λ̂ = 0
            out["e_lb"].append(lb)
        vals = {"alpha": np.stack(alpha, 1), "beta": np.stack(beta, 1),
                "kappa": np.stack(kappa, 1)}
        if st.n_elliptic:
            vals.update({key: np.stack(v, 1) for key, v in out.items()})
            vals["e_chart"] = _charts(vals["e_c0"], vals["e_G0"])
        return vals

    def multipliers(self, F: np.ndarray) -> np.ndarray:
        """The S-lemma variables at internal forces F (N, k): per soft-elliptic contact the
        shifted multiplier λ̂ = λ̃ − e_lb that maximizes ψ (strictly positive), then the
        slacks z = w²/(ν̂ + λ̂) (raised by 10⁻⁹ relative: strictly inside their rows),
        (N, 5 n_elliptic)."""
        v = self.values
        s2 = np.maximum(1.0 - self.norm2(F[:, None])[:, 0], EPS_NORM / 10)[:, None]
        ch = v["e_c0"] + np.einsum("neik,nk->nei", v["e_Cf"], F)
        w = v["e_w0"] + np.einsum("neik,nk->nei", v["e_W1"], F)
        lb = v["e_lb"]
        alpha = np.einsum("nei,i,nei->ne", ch, friction.J_LORENTZ, ch) - s2 * lb
        lam = friction.psi_max(w / np.sqrt(s2)[..., None], v["e_nu"], alpha / s2)[1]
        return np.maximum(np.where(np.isfinite(lam), lam, 0.0), 1e-12)

    def with_angles(self, F: np.ndarray, sampled: bool = False) -> ProblemData:
        """Spatial: these data with the tracked tangent angles φ0 set to the N_BRANCHES
        lowest local minima of the exact margin function at internal forces F (N, k)
        (:func:`planner.dynamics.friction.exact_tangent_angles`), or with ``sampled`` to
        the lowest sampled ones (:func:`~planner.dynamics.friction.sampled_tangent_angles`:
        the start angles of the interior-point first passes, which move them there at
        every step anyway).  Planar: unchanged."""
        if not self.structure.spatial:
            return self
        v = self.values
        st = self.structure
        s2 = lambda: np.maximum(1.0 - self.norm2(F[:, None])[:, 0], 0.0)  # noqa: E731
        phi = self._source._angle_forms.angles(F, N_BRANCHES, sampled, rows=self._rows)
        if phi is None:  # the numpy twin
            centres = v["c0"] + np.einsum("nick,nk->nic", v["Cf"], F)
            grams = s2()[:, None, None, None] * v["G0"]
            angles = friction.sampled_tangent_angles if sampled else \
                friction.exact_tangent_angles
            phi = angles(centres, grams, v["nrm"], v["mu"], N_BRANCHES)
        out = object.__new__(ProblemData)
        out.__dict__.update(self.__dict__)
        new = {"phi0": phi.reshape(len(F), st.n, N_BRANCHES)}
        if st.n_elliptic:  # the tangency points of every elliptic cone at F
            ch = v["e_c0"] + np.einsum("neik,nk->nei", v["e_Cf"], F)
            new["e_chart"] = _charts(ch, s2()[:, None, None, None] * v["e_G0"])
        # the other entries read through (taken rows stay untaken until they are read)
        out.values = _Overlay(new, v)
        out.params = self.table.replace(self.params, new)
        return out

    def __len__(self) -> int:
        return self.params.shape[0]

    @property
    def Gamma_F_pinv(self) -> np.ndarray:
        """P = Γ_F⁺ (N, n_q, k) of the closed forms (38) (:attr:`GraspBatch.projections`)."""
        return self.arrays["Gamma_F_pinv"]

    @property
    def null_projector(self) -> np.ndarray:
        """N = I − Γ_F⁺Γ_F (N, n_q, n_q) of the closed forms (41)
        (:attr:`GraspBatch.projections`)."""
        return self.arrays["null_projector"]

    @property
    def batch(self):
        """The :class:`~planner.analysis.GraspBatch` of these data (taken lazily)."""
        if self._idx is not None:
            self._batch, self._idx = self._batch.take(self._idx), None
        return self._batch

    def take(self, idx) -> ProblemData:
        """The data of the configurations ``idx`` (no recomputation, no copy of the
        grasp batch until it is asked for)."""
        idx = np.asarray(idx, dtype=int).reshape(-1)
        n = len(self)
        if len(idx):
            lo, hi = idx.min(), idx.max()
            if lo < 0:  # numpy's negative indices, as row numbers
                idx = np.where(idx < 0, idx + n, idx)
                lo, hi = idx.min(), idx.max()
            if lo < 0 or hi >= n:
                raise IndexError(f"ProblemData.take: rows {lo} … {hi} of {n}")
        if len(idx) == n and (n == 0 or (idx[0] == 0 and (np.diff(idx) == 1).all())):
            return self  # every row in order: these data (immutable), nothing to take
        out = object.__new__(ProblemData)
        if self._idx is None:
            out._batch, out._idx = self._batch, idx
        else:
            out._batch, out._idx = self._batch, self._idx[idx]
        out._source, out._rows = self._source, idx if self._rows is None else self._rows[idx]
        out.options, out.structure, out.table = self.options, self.structure, self.table
        out._faces, out._tangents = {}, None
        out.arrays = _TakenRows(self.arrays, idx)
        out.mu_eff = out.arrays["mu_eff"]
        out.values = _TakenRows(self.values, idx)
        out.params = self.params[idx]
        if hasattr(self, "sigma"):
            out.sigma = self.sigma[idx]
        return out

    # ------------------------------------------------------------------ closed forms
    def norm2(self, F: np.ndarray) -> np.ndarray:
        """‖Γ_F⁺ f‖² at F (N, ..., k)."""
        return quadratic_form(F, self.values["R"])

    def measures(self, F: np.ndarray) -> dict[str, np.ndarray]:
        """(w̄_G, w_G, η) at F (N, ..., k) from the closed forms (∞ / 0 outside (45)), and
        s² = 1 − ‖·‖²; compiled (:func:`planner.search.checks.point_measures`), this the
        numpy twin."""
        v = self.values
        n_cfg, k = F.shape[0], F.shape[-1]
        G = F.reshape(n_cfg, math.prod(F.shape[1:-1]), k)  # (N, T, k)
        shape = F.shape[:-1]
        out = point_measures(G, self.params, self.table, self.structure.m)
        if out is not None:
            return {key: a.reshape(shape) for key, a in out.items()}
        s2 = 1.0 - np.einsum("nti,nti->nt", G @ v["R"], G)  # quadratic_form, inline
        b = v["b_g"][:, None, :] + G @ v["B"].transpose(0, 2, 1)
        q = np.einsum("nti,nti->nt", b @ v["Q0inv"], b)
        ok = s2 > 0
        eta = np.divide(q, s2, out=np.full(q.shape, np.inf), where=ok)
        w_G = np.where(ok, v["w_G0"][:, None] * np.maximum(s2, 0.0) ** (self.structure.m / 2),
                       0.0)
        w_bar = np.where(eta <= 1, (1 - np.minimum(eta, 1)) * w_G, 0.0)
        return {"w_bar": w_bar.reshape(shape), "w_G": w_G.reshape(shape),
                "eta": eta.reshape(shape), "s2": s2.reshape(shape)}

    def value(self, F: np.ndarray, objective: str) -> np.ndarray:
        """The value to maximize: w̄_G, w_G or −η at F (N, ..., k)."""
        m = self.measures(F)
        return {"wbar": m["w_bar"], "wG": m["w_G"], "eta": -m["eta"]}[objective]

    @cached_property
    def planar_faces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(α, β, κ) of the exact planar faces (δ included)."""
        v = self.values
        return v["alpha"], v["beta"], v["kappa"]

    def polyhedral_faces(self, inner: bool, n_dirs: int = friction.N_FACE_DIRS
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(α, β, κ) of polyhedral cones around the effective cones (planar: the exact
        faces): ``inner`` ⊂ exact cone ⊂ outer (:func:`planner.dynamics.friction.
        polyhedral_faces`).  The minimum margin δ shifts the centres like the NLP's."""
        if not self.structure.spatial:
            return self.planar_faces
        key = (inner, n_dirs)
        cached = self._faces.get(key)
        if cached is not None:
            return cached
        a = self.arrays
        delta = self.options.min_margin
        if not self.structure.soft:
            out = friction.compiled_face_coefficients(a["f_Cg"], a["centre_maps"], a["grams"],
                                                      a["normals"], self.mu_eff, delta, inner,
                                                      n_dirs)
            if out is not None:
                self._faces[key] = out
                return out
        mu = self.mu_eff[:, None]  # the numpy twin
        shift = (delta * np.sqrt(1 + mu**2) / mu)[..., None] * a["normals"]  # (N, n, 3)
        if self._tangents is None:  # of the normals: shared by the cones
            self._tangents = friction.tangent_basis(a["normals"])
        tangents = self._tangents
        if self.structure.soft:
            faces = friction.soft_faces(a["normals"], mu, a["gamma"],
                                        np.array(self.structure.soft), inner, n_dirs, tangents)
            shift = np.concatenate([shift, np.zeros(shift.shape[:-1] + (1,))], axis=-1)
        else:
            faces = friction.polyhedral_faces(a["normals"], mu, inner, n_dirs, tangents)
        out = self._faces[key] = face_coefficients(a["f_Cg"] - shift, self.contact_centre_maps,
                                                   self.contact_grams, faces)
        return out

    @property
    def contact_grams(self) -> np.ndarray:
        """S_i = (H_F W_τ N W_τ H_Fᵀ)_ii (N, n, c, c): the Gram matrices of (44) at s = 1."""
        return self.arrays["grams"]

    @property
    def contact_centre_maps(self) -> np.ndarray:
        """(H_F W_τ Γ_F⁺)_i (N, n, c, k): the centre of E_i is f_Cg,i + this · f_I."""
        return self.arrays["centre_maps"]

    def exact_margins(self, F: np.ndarray, norm2: np.ndarray | None = None) -> np.ndarray:
        """Exact friction margins (N, T, n) [N] at the effective μ at internal forces
        F (N, T, k), from the closed forms of (44); −∞ outside the norm ellipsoid (45).
        ``norm2``: :meth:`norm2` at F where the caller has it.
        The searches' own checks: planar the exact faces, spatial point contacts
        :func:`planner.dynamics.friction.exact_spatial_margins` (compiled); every result
        is verified again by the analysis' own test (:func:`~planner.search.result.
        build_results`)."""
        n_cfg, T, _ = F.shape
        st = self.structure
        s2 = 1.0 - (self.norm2(F) if norm2 is None else norm2)
        if not st.spatial:  # the exact faces: min over both edges of α + δ + βᵀf − κ s
            alpha, beta, kappa = self.planar_faces
            s = np.sqrt(np.maximum(s2, 0.0))
            g = (alpha + self.options.min_margin)[:, None, :] + F @ np.swapaxes(beta, 1, 2) \
                - kappa[:, None, :] * s[..., None]
            m = g.reshape(n_cfg, T, st.n, 2).min(axis=-1)
            return np.where((s2 < 0)[..., None], -np.inf, m)
        centres, grams, normals, mu = self._ellipsoids(F, s2)
        if st.soft:
            gam = np.broadcast_to(self.arrays["gamma"][:, None], (n_cfg, T, st.n))
            m = friction.margins(friction.ForceEllipsoids(centres, grams), normals, mu, gam,
                                 np.array(st.soft))
        else:
            m = friction.exact_spatial_margins(centres, grams, normals, mu)
        return np.where((s2 < 0)[..., None], -np.inf, m)

    def smallest_margins(self, F: np.ndarray, norm2: np.ndarray | None = None) -> np.ndarray:
        """The smallest of :meth:`exact_margins` over the contacts (N, T) [N] — the same
        numbers; spatial point contacts compute the exact margin only of the contacts
        that can be the smallest (:func:`planner.dynamics.friction.exact_smallest_margins`).
        Without ``norm2``, :meth:`norm_and_margins`."""
        st = self.structure
        if not st.spatial or st.soft:
            return self.exact_margins(F, norm2).min(axis=-1)
        if norm2 is None:
            return self.norm_and_margins(F)[1]
        s2 = 1.0 - norm2
        m = friction.exact_smallest_margins(*self._ellipsoids(F, s2))
        return np.where(s2 < 0, -np.inf, m)

    def norm_and_margins(self, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`norm2` and :meth:`smallest_margins` at F (N, T, k): (N, T) each, in one
        compiled pass from the closed forms — planar the exact faces
        (:func:`planner.search.checks.face_margins`), spatial point contacts the exact cone
        test (:func:`planner.dynamics.friction.exact_point_margins`) — agreeing with the
        numpy twin (:meth:`norm2`, then :meth:`smallest_margins` with it) to rounding."""
        st = self.structure
        out = None
        if not st.spatial:
            out = face_margins(F, self.params, self.table, 2 * st.n, self.options.min_margin)
        elif not st.soft:
            out = self._source._test_forms.margins(F, rows=self._rows)
        if out is not None:
            return out
        n2 = self.norm2(F)
        return n2, self.smallest_margins(F, n2)

    @cached_property
    def _test_forms(self) -> friction.PointForms:
        """The closed forms of the exact cone test of spatial point contacts (μ_eff per
        configuration), converted once (:meth:`norm_and_margins`; data taken from these
        read them by row index, no copies)."""
        a = self.arrays
        return friction.PointForms(self.values["R"], a["f_Cg"], a["centre_maps"], a["grams"],
                                   a["normals"], self.mu_eff)

    def pass_io(self, sampled: bool, margin_floor: float, norm_ceiling: float,
                compl_tol: float, feas_tol: float
                ) -> tuple[np.ndarray, np.ndarray, tuple] | None:
        """The checks of a pass of local solves in the C loop's terms (``ipm.c``'s io,
        :class:`~planner.search.solvers.interface.PassChecks`): sizes, the row of every
        problem in the source data, the C functions of :meth:`with_angles`,
        :meth:`norm_and_margins` and the compiled KKT certificate
        (:func:`planner.search.checks.kkt_residuals`) and the closed forms they read; the
        thresholds of :func:`~planner.search.candidates.feasible` and of the certificate;
        and what keeps the arrays alive.  None for soft contacts or without the compiled
        libraries (the Python paths then run)."""
        st = self.structure
        functions = _pass_functions()
        if not st.spatial or st.soft or functions is None or st.n > 64 or st.k > 64:
            return None  # (cone.c's point tests take up to 64 contacts and dimensions)
        src = self._source
        angles, tests = src._angle_forms, src._test_forms
        rows = np.ascontiguousarray(np.arange(len(self)) if self._rows is None else
                                    self._rows, dtype=np.int64)
        io = np.array([st.n, st.k, N_BRANCHES, int(sampled), len(src),
                       self.table.offsets["phi0"][0], address(rows), *functions,
                       *angles.addresses, *tests.addresses], dtype=np.int64)
        io_d = np.array([margin_floor, norm_ceiling, compl_tol, feas_tol])
        return io, io_d, (rows, angles, tests)

    @cached_property
    def _angle_forms(self) -> friction.PointForms:
        """The closed forms of the tracked tangent angles (the NLP's σ-scaled rows, μ per
        contact), converted once (:meth:`with_angles`)."""
        v = self.values
        return friction.PointForms(v["R"], v["c0"], v["Cf"], v["G0"], v["nrm"], v["mu"],
                                   per_contact=True)

    def _ellipsoids(self, F: np.ndarray, s2: np.ndarray):
        """The fingertip-force ellipsoids (44) at internal forces F (N, T, k) with s² = 1 −
        ‖·‖² (N, T): centres (N, T, n, 3), Gram matrices (N, T, n, 3, 3), and per contact
        the normals (N, T, n, 3) and the effective μ (N, T, n)."""
        n_cfg, T, _ = F.shape
        n, c = self.structure.n, self.structure.c
        centres = self.arrays["f_Cg"][:, None] + np.einsum("nick,ntk->ntic",
                                                           self.contact_centre_maps, F)
        grams = np.maximum(s2, 0.0)[..., None, None, None] * self.contact_grams[:, None]
        normals = self.arrays["normals"][:, None]
        if T > 1:  # (a single point per configuration has the shapes already)
            normals = np.broadcast_to(normals, (n_cfg, T, n, min(c, 3)))
        mu = np.empty((n_cfg, T, n))
        mu[...] = self.mu_eff[:, None, None]
        return centres, grams, normals, mu

    def start_vector(self, F: np.ndarray, multipliers: bool = True) -> np.ndarray:
        """NLP variables at internal forces F (N, k): F and, for soft-elliptic contacts in
        the lifted form (``multipliers``), the S-lemma multipliers that maximize ψ there
        (:meth:`multipliers`)."""
        F = np.asarray(F, dtype=float)
        if not self.structure.n_elliptic or not multipliers:
            return F
        return np.concatenate([F, self.multipliers(np.nan_to_num(F))], axis=1)
