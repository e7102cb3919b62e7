"""Circular friction cones (c = 3): the exact semi-infinite test, its C twin, the S-lemma.

* Exact (:func:`spatial_margins`): by the semi-infinite form of docs/method.md the margin is
  min over the tangent angle φ of h(φ) = [a(φ)ᵀc − ‖Lᵀa(φ)‖]/√(1+μ²),
  a(φ) = μ n − cos φ t₁ − sin φ t₂.  With Q(φ) = a(φ)ᵀ L Lᵀ a(φ) (a trigonometric
  polynomial of degree 2) the stationarity condition h'(φ) = 0, squared, is
  4 (c₁ sin φ − c₂ cos φ)² Q(φ) − Q'(φ)² = 0: a trigonometric polynomial of degree 4, so
  with t = tan(φ/2) a real polynomial of degree 8.  Every stationary point of h — the global
  minimizer among them, however many local minima h has — is a root; h is evaluated at the
  roots, at 24 fixed angles and at the minimizer of the linear part, and the smallest value
  is the margin.  No sampling decides feasibility; the samples only cover degenerate cases
  (h constant, a vanishing polynomial).
* Compiled (``exact_*``): the same form in ``cone.c`` (real roots isolated in the Bernstein
  basis), the searches' own checks and the tangency hooks of the interior-point loop.
* S-lemma (:func:`s_lemma`): E ⊂ K iff nᵀc ≥ ‖Lᵀn‖ and some λ ≥ 0 makes
  [[cᵀQc − λ, cᵀQL], [LᵀQc, LᵀQL + λI]] ⪰ 0 with Q = (1+μ²) n nᵀ − I.  By a Schur
  complement that is max over λ of ψ(λ) = cᵀQc − λ − Σ_j w_j²/(ν_j + λ) ≥ 0 (ν, V the
  eigenpairs of LᵀQL, w = VᵀLᵀQc), a concave 1-D maximization.  The full-search NLP uses
  this form (:mod:`planner.search.nlp`); here it is the independent second test.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
from numpy.polynomial import polynomial as _poly

from planner.dynamics.friction.common import sym_sqrt, tangent_basis
from planner.kernels import address, c_library


def _basis_coefficients() -> np.ndarray:
    """(1 + t²)⁴ e^{ikφ} = (1 + it)^{4+k} (1 − it)^{4−k} with t = tan(φ/2), k = −4 … 4:
    the coefficients (ascending powers of t) as the rows of a 9 × 9 complex matrix."""
    T = np.zeros((9, 9), dtype=complex)
    for row, k in enumerate(range(-4, 5)):
        p = np.array([1.0 + 0j])
        for _ in range(4 + k):
            p = _poly.polymul(p, [1.0, 1j])
        for _ in range(4 - k):
            p = _poly.polymul(p, [1.0, -1j])
        T[row, :len(p)] = p
    return T


_T_HALF_ANGLE = _basis_coefficients()
FIXED_ANGLES = np.arange(24) * (2 * np.pi / 24)  # [rad] the angles h is always evaluated at
_PHI_FFT = np.arange(16) * (2 * np.pi / 16)


def local_frame(centres, grams, normals):
    """Centres (..., 3) and Gram matrices (..., 3, 3) in the contact frames (n, t₁, t₂) of
    :func:`tangent_basis`: (c_l, G_l)."""
    t1, t2 = tangent_basis(normals)
    B = np.stack([np.asarray(normals, float), t1, t2], axis=-2)  # rows n, t₁, t₂
    cl = (B @ np.asarray(centres, float)[..., None])[..., 0]
    return cl, B @ np.asarray(grams, float) @ np.swapaxes(B, -1, -2)


def margin_function(phi, cl, Gl, mu):
    """h(φ)·√(1+μ²) at angles phi (..., S): a(φ)ᵀc − (a(φ)ᵀ G a(φ))^½ in the local frame."""
    co, si = np.cos(phi), np.sin(phi)
    E = lambda x: x[..., None]  # noqa: E731
    Q = (E(mu) ** 2 * E(Gl[..., 0, 0]) - 2 * E(mu) * (E(Gl[..., 0, 1]) * co + E(Gl[..., 0, 2]) * si)
         + E(Gl[..., 1, 1]) * co**2 + 2 * E(Gl[..., 1, 2]) * co * si + E(Gl[..., 2, 2]) * si**2)
    return (E(mu) * E(cl[..., 0]) - E(cl[..., 1]) * co - E(cl[..., 2]) * si
            - np.sqrt(np.maximum(Q, 0.0)))


def spatial_margins(centres, grams, normals, mu) -> np.ndarray:
    """Exact margins of ellipsoids in circular cones (..., n) [N] (see module docstring).

    centres (..., 3), grams (..., 3, 3) = L Lᵀ, normals (..., 3) unit, μ broadcastable to
    normals[..., 0].
    """
    cl, w, mu, free = _free_angles(centres, grams, normals, mu)
    rows, co, si = _trig_rows(free)
    base = (mu * cl[..., 0])[..., None]
    # h·√(1+μ²) at the free angles and at the fixed ones (:func:`_stationary`'s values)
    at_free = base - cl[..., 1:2] * co - cl[..., 2:3] * si - \
        np.sqrt(np.maximum((rows @ w[..., None])[..., 0], 0.0))
    at_fixed = base - cl[..., 1:2] * _CO_FIXED - cl[..., 2:3] * _SI_FIXED - \
        np.sqrt(np.maximum(w @ _Q_FIXED, 0.0))
    return np.minimum(at_free.min(axis=-1), at_fixed.min(axis=-1)) / np.sqrt(1 + mu**2)


CONE_SOURCE = Path(__file__).with_name("cone.c")
CONE_HEADER = CONE_SOURCE.with_name("cone.h")  # what other C code calls (ipm.c)


@cache
def cone_library():
    """``cone.c`` compiled (once per machine, :func:`planner.kernels.c_library`), or None;
    the interior-point loop calls its tangency hooks (``cone.h``) through pointers into
    it (:mod:`planner.search.solvers.ipm`)."""
    return c_library([], CONE_SOURCE.read_text(), "cone_test", init="dmgrasp_cone_init",
                     headers=(CONE_HEADER,),
                     signatures={"dmgrasp_cone_margins": "LLLPDPPP",
                                 "dmgrasp_spatial_margins": "LPPPPP",
                                 "dmgrasp_smallest_margins": "LLPPPPP",
                                 "dmgrasp_line_refine": "LLLL" + "P" * 8 + "DPP",
                                 "dmgrasp_point_margins": "LLLLPL" + "P" * 9,
                                 "dmgrasp_point_angles": "LLLPL" + "P" * 7 + "LLP",
                                 "dmgrasp_polyhedral_faces": "LLLLLD" + "P" * 8,
                                 "dmgrasp_tangent_angles": "LPPPPLP",
                                 "dmgrasp_sampled_angles": "LPPPPLP"})


CHECK_SOURCE = CONE_SOURCE.with_name("check.c")  # the results' independent test


@cache
def check_library():
    """``check.c`` compiled (:func:`planner.kernels.c_library`), or None: the results'
    independent exact test (:func:`checked_spatial_margins`)."""
    return c_library([], CHECK_SOURCE.read_text(), "cone_check",
                     signatures={"dmgrasp_check_margins": "L" + "P" * 6})


def checked_spatial_margins(centres, grams, normals, mu) -> np.ndarray:
    """:func:`spatial_margins` compiled (``check.c``): the same candidates — the real
    parts of all eight roots of the stationarity polynomial, the linear part's minimizer,
    the 24 fixed angles — with the roots found by Aberth's simultaneous iteration instead
    of the companion matrix's eigenvalues, and neither by ``cone.c``'s real-root isolation:
    the results' independent check (:func:`planner.search.result.build_results`), which
    thereby tests a search's point by another method than the search's own.  The two forms
    agree to rounding (tests/dynamics/test_cone_spatial.py).  Contacts the iteration leaves
    undecided (500 sweeps; or an input not finite) are tested by :func:`spatial_margins`;
    without a C compiler this is :func:`spatial_margins`."""
    lib = check_library()
    if lib is None or np.size(centres) == 0:
        return spatial_margins(centres, grams, normals, mu)
    shape, ptrs, keep = _cone_inputs(centres, grams, normals, mu)
    out = np.empty(len(keep[0]))
    lib.dmgrasp_check_margins(len(out), *ptrs, address(_CHECK_MAPS), address(out))
    undecided = np.isnan(out).nonzero()[0]
    if len(undecided):
        C, G, Nr, M = keep
        out[undecided] = spatial_margins(C[undecided], G[undecided].reshape(-1, 3, 3),
                                         Nr[undecided], M[undecided])
    return out.reshape(shape)


def _broadcast(a, shape) -> np.ndarray:
    """a as a C-contiguous float array of ``shape`` (broadcast into a new array where it
    has another shape: one assignment, cheaper than np.broadcast_to and a copy)."""
    a = np.asarray(a, dtype=float)
    if a.shape == shape:
        return np.ascontiguousarray(a)
    out = np.empty(shape)
    out[...] = a
    return out


def _cone_inputs(centres, grams, normals, mu):
    """The contacts as cone.c's and check.c's loops read them, (m, 3), (m, 9), (m, 3), (m,):
    every input broadcast to the shape of all of them (as numpy's test broadcasts)."""
    shape = np.broadcast_shapes(np.shape(centres)[:-1], np.shape(grams)[:-2],
                                np.shape(normals)[:-1], np.shape(mu))
    C = _broadcast(centres, shape + (3,)).reshape(-1, 3)
    G = _broadcast(grams, shape + (3, 3)).reshape(-1, 9)
    Nr = _broadcast(normals, shape + (3,)).reshape(-1, 3)
    M = _broadcast(mu, shape).reshape(-1)
    return shape, [address(a) for a in (C, G, Nr, M)], (C, G, Nr, M)


def exact_spatial_margins(centres, grams, normals, mu) -> np.ndarray:
    """:func:`spatial_margins` computed by ``cone.c`` (the same semi-infinite form; the real
    roots of the stationarity polynomial isolated in the Bernstein basis instead of the
    companion matrix's eigenvalues), 3–4 µs per contact against ~13 µs; the searches' own
    checks.  The two agree to ~1e-13 N, to ~1e-8 N where an ellipsoid vanishes; without a C
    compiler this is :func:`spatial_margins`.  Results are verified by another root
    method, :func:`checked_spatial_margins` (:func:`planner.search.result.build_results`)."""
    lib = cone_library()
    if lib is None or np.size(centres) == 0:
        return spatial_margins(centres, grams, normals, mu)
    shape, ptrs, keep = _cone_inputs(centres, grams, normals, mu)
    out = np.empty(len(keep[0]))
    lib.dmgrasp_spatial_margins(len(out), *ptrs, address(out))
    return out.reshape(shape)


def exact_smallest_margins(centres, grams, normals, mu) -> np.ndarray:
    """The smallest of :func:`exact_spatial_margins` over the contacts (the axis before the
    components: centres (..., n, 3)), (...) [N] — the same numbers, computed in ``cone.c``
    only for the contacts that can be the smallest (a lower bound of each contact's margin
    against the exact margins found; the feasibility tests of the searches need no more).
    NaN where a margin is NaN; without a C compiler the minimum of
    :func:`spatial_margins`."""
    c = np.asarray(centres, dtype=float)
    if c.ndim < 2:
        raise ValueError(f"exact_smallest_margins: centres of shape {c.shape}; give them as "
                         "(..., n, 3), the contacts on the axis before the components")
    lib = cone_library()
    n = c.shape[-2]
    if lib is None or c.size == 0 or n > 64:
        return exact_spatial_margins(centres, grams, normals, mu).min(axis=-1)
    shape, ptrs, keep = _cone_inputs(centres, grams, normals, mu)
    out = np.empty(len(keep[0]) // n)
    lib.dmgrasp_smallest_margins(len(out), n, *ptrs, address(out))
    return out.reshape(shape[:-1])


def exact_line_crossings(origin, step, R, f_Cg, centre_maps, grams, normals, mu,
                         delta: float, ts) -> np.ndarray | None:
    """The first exactly feasible point on lines through the internal-force space, in
    ``cone.c``: per configuration (N rows) the line f(t) = origin + t step (N, k), the
    norm matrix R (N, k, k) of (45), the ellipsoids' closed forms (44) — f_Cg (N, n, 3),
    centre maps (N, n, 3, k), Gram matrices at s = 1 (N, n, 3, 3) — the normals (N, n, 3)
    and μ (N, n); samples ts (N, T) of t in increasing order.  Returns (N,): the first
    sample whose smallest exact margin (:func:`exact_smallest_margins`) is ≥ ``delta``, or
    where the sample before it is not, the crossing between them by regula falsi
    (Illinois) to a bracket of 1e-12, its feasible end; NaN where no sample is feasible.
    None without a C compiler (or beyond 64 contacts or dimensions): the caller's numpy
    loop (:func:`planner.search.basis.basis_points`, the twin) runs instead."""
    arrays = [np.ascontiguousarray(a, dtype=float) for a in
              (origin, step, R, f_Cg, centre_maps, grams, normals, mu, ts)]
    if arrays[0].ndim != 2 or arrays[3].ndim != 3:
        raise ValueError(f"exact_line_crossings: origin {arrays[0].shape} and f_Cg "
                         f"{arrays[3].shape}; give them as (N, k) and (N, n, 3)")
    (N, k), n = arrays[0].shape, arrays[3].shape[1]
    T = arrays[8].shape[-1] if arrays[8].ndim else 0
    want = [(N, k), (N, k), (N, k, k), (N, n, 3), (N, n, 3, k), (N, n, 3, 3), (N, n, 3),
            (N, n), (N, T)]
    names = ("origin", "step", "R", "f_Cg", "centre_maps", "grams", "normals", "mu", "ts")
    for name, a, shape in zip(names, arrays, want, strict=True):
        if a.shape != shape:  # (the C loop reads these sizes: never past an array's end)
            raise ValueError(f"exact_line_crossings: {name} has shape {a.shape}, expected "
                             f"{shape} for N = {N} lines, k = {k}, n = {n} contacts")
    lib = cone_library()
    if lib is None or n > 64 or k > 64 or N == 0:
        return None
    out = np.empty(N)
    rc = lib.dmgrasp_line_refine(N, n, k, T, *[address(a) for a in arrays[:8]], float(delta),
                                 address(arrays[8]), address(out))
    if rc != 0:  # pragma: no cover - the sizes are checked above
        raise RuntimeError("dmgrasp_line_refine failed")
    return out


class PointForms:
    """The closed forms (44) of N configurations' ellipsoids as ``cone.c`` reads them, row
    by row — R (N, k, k), f_Cg (N, n, 3), centre maps (N, n, 3, k), Gram matrices at s = 1
    (N, n, 3, 3), the normals (N, n, 3) and μ, one per configuration (N,) or, with
    ``per_contact``, per contact (N, n) — as C-contiguous float arrays whose shapes are
    checked once (the C loops read these sizes: never past an array's end), with their
    addresses: the exact cone test (:meth:`margins`) and the tangent angles
    (:meth:`angles`) at internal forces, as often as a search asks, without converting them
    again (:meth:`planner.search.problem.ProblemData.norm_and_margins`)."""

    __slots__ = ("N", "n", "k", "per_contact", "_arrays", "_addresses")

    def __init__(self, R, f_Cg, centre_maps, grams, normals, mu, per_contact: bool = False):
        arrays = [np.ascontiguousarray(a, dtype=float) for a in
                  (R, f_Cg, centre_maps, grams, normals, mu)]
        if arrays[1].ndim != 3 or arrays[0].ndim != 3:
            raise ValueError(f"point forms: R {arrays[0].shape} and f_Cg {arrays[1].shape}; "
                             "give them as (N, k, k) and (N, n, 3)")
        N, k, n = arrays[1].shape[0], arrays[0].shape[-1], arrays[1].shape[1]
        want = [(N, k, k), (N, n, 3), (N, n, 3, k), (N, n, 3, 3), (N, n, 3),
                (N, n) if per_contact else (N,)]
        names = ("R", "f_Cg", "centre_maps", "grams", "normals", "mu")
        for name, a, shape in zip(names, arrays, want, strict=True):
            if a.shape != shape:
                raise ValueError(f"point forms: {name} has shape {a.shape}, expected {shape} "
                                 f"for N = {N} configurations, k = {k}, n = {n} contacts")
        self.N, self.n, self.k, self.per_contact = N, n, k, per_contact
        self._arrays = arrays  # (kept alive: C reads them through the addresses)
        self._addresses = [address(a) for a in arrays]

    def __reduce__(self):
        """Copies and pickles rebuild the forms (their addresses are those of the copy's
        arrays, never the original's)."""
        return (_point_forms, (*self._arrays, self.per_contact))

    @property
    def addresses(self) -> list[int]:
        """The addresses of the six arrays (R, f_Cg, centre maps, Gram matrices, normals,
        μ), for C that calls cone.c's point tests itself (``ipm.c``); valid while these
        forms live."""
        return list(self._addresses)

    def _points(self, F, rows, ndim: int, who: str) -> tuple[np.ndarray, np.ndarray | None]:
        """F as C reads it and the configuration of each of its rows (None: row r is
        configuration r), checked against these forms."""
        F = np.ascontiguousarray(F, dtype=float)
        M = self.N if rows is None else len(rows)
        if F.ndim != ndim or F.shape[0] != M or F.shape[-1] != self.k:
            shape = "(N, T, k)" if ndim == 3 else "(N, k)"
            raise ValueError(f"{who}: F has shape {F.shape}; give it as {shape} with N = "
                             f"{M}, k = {self.k}")
        if rows is not None:
            rows = np.ascontiguousarray(rows, dtype=np.int64)
            if rows.ndim != 1:
                raise ValueError(f"{who}: the rows are one index per row of F")
        return F, rows

    def _rows_refused(self, rc: int, rows, who: str) -> None:
        """The error of a C call that refused ``rows`` (cone.c checks them: rc 2)."""
        if rc == 2:
            raise ValueError(f"{who}: the rows index {self.N} configurations; got "
                             f"{np.asarray(rows).min()} … {np.asarray(rows).max()}")
        if rc:  # pragma: no cover - the sizes are checked before the call
            raise RuntimeError(f"{who}: cone.c failed ({rc})")

    def margins(self, F, rows: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray] | None:
        """(‖·‖² of (45) (M, T), the smallest exact margin (M, T) [N], −∞ outside (45)) at
        internal forces F (M, T, k) of the configurations ``rows`` (M,) (default: every
        configuration, M = N): :func:`exact_point_margins`."""
        if self.per_contact:
            raise ValueError("exact_point_margins: μ is one per configuration, (N,)")
        F, rows = self._points(F, rows, 3, "exact_point_margins")
        lib = cone_library()
        if lib is None or self.n > 64 or self.k > 64:
            return None
        M, T = F.shape[:2]
        norm2, margin = np.empty((M, T)), np.empty((M, T))
        if M and T:
            rc = lib.dmgrasp_point_margins(M, self.n, self.k, T, address(F), self.N,
                                           None if rows is None else address(rows),
                                           *self._addresses, address(norm2), address(margin))
            self._rows_refused(rc, rows, "exact_point_margins")
        return norm2, margin

    def angles(self, F, count: int = 2, sampled: bool = False,
               rows: np.ndarray | None = None) -> np.ndarray | None:
        """The tangent angles (M, n, count) [rad] at internal forces F (M, k) of the
        configurations ``rows`` (M,) (default: every configuration):
        :func:`exact_point_angles`."""
        if not self.per_contact:
            raise ValueError("exact_point_angles: μ is one per contact, (N, n)")
        F, rows = self._points(F, rows, 2, "exact_point_angles")
        lib = cone_library()
        if lib is None or self.n > 64 or self.k > 64 or count > 8:
            return None
        M = F.shape[0]
        out = np.empty((M, self.n, count))
        if M and self.n:
            rc = lib.dmgrasp_point_angles(M, self.n, self.k, address(F), self.N,
                                          None if rows is None else address(rows),
                                          *self._addresses, count, int(sampled), address(out))
            self._rows_refused(rc, rows, "exact_point_angles")
        return out


def _point_forms(R, f_Cg, centre_maps, grams, normals, mu, per_contact):
    return PointForms(R, f_Cg, centre_maps, grams, normals, mu, per_contact=per_contact)


def exact_point_margins(F, R, f_Cg, centre_maps, grams, normals, mu
                        ) -> tuple[np.ndarray, np.ndarray] | None:
    """‖·‖² of (45) and the smallest exact margin [N] at internal forces F (N, T, k), from
    the ellipsoids' closed forms (44) — R (N, k, k), f_Cg (N, n, 3), centre maps
    (N, n, 3, k), Gram matrices at s = 1 (N, n, 3, 3) — the normals (N, n, 3) and one μ
    per configuration (N,), in one pass of ``cone.c``: (norm2 (N, T), margin (N, T)), the
    margin −∞ outside (45).  The same test as :func:`exact_smallest_margins` of the
    ellipsoids at F (the sums of the closed forms in index order: the numpy twin,
    :meth:`planner.search.problem.ProblemData.smallest_margins`, agrees to rounding).
    None without a C compiler (or beyond 64 contacts or dimensions).  Repeated tests of the
    same configurations: :class:`PointForms`."""
    return PointForms(R, f_Cg, centre_maps, grams, normals, mu).margins(F)


def exact_point_angles(F, R, f_Cg, centre_maps, grams, normals, mu, count: int = 2,
                       sampled: bool = False) -> np.ndarray | None:
    """The tangent angles of every contact at internal forces F (N, k) [rad], (N, n, count),
    from the closed forms of :func:`exact_point_margins` with μ per contact (N, n):
    :func:`exact_tangent_angles` of the ellipsoids at F (with ``sampled``,
    :func:`sampled_tangent_angles`) in one pass of ``cone.c``; the ellipsoids' factors
    scaled by s = √max(1 − ‖F‖², 0).  None without a C compiler (or beyond 64 contacts or
    dimensions, or 8 angles)."""
    return PointForms(R, f_Cg, centre_maps, grams, normals, mu, per_contact=True).angles(
        F, count, sampled)


def compiled_face_coefficients(f_Cg, centre_maps, grams, normals, mu, delta: float,
                               inner: bool, n_dirs: int
                               ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The closed-form margins α + βᵀf − κ s, shapes (N, n·d), (N, n·d, k), (N, n·d), of
    the polyhedral cones of circular cones (:func:`~planner.dynamics.friction.
    polyhedral_faces`, d = ``n_dirs``) from the ellipsoids' closed forms of
    :func:`exact_point_margins` — the centres shifted by the minimum margin δ along the
    normal (the NLP's form), one μ per configuration (N,) — in one pass of ``cone.c``:
    the numbers of the numpy twin (:meth:`planner.search.problem.ProblemData.
    polyhedral_faces`) to rounding.  None without a C compiler."""
    N, n = np.shape(f_Cg)[:2]
    k = np.shape(centre_maps)[-1]
    arrays = [np.ascontiguousarray(a, dtype=float) for a in
              (f_Cg, centre_maps, grams, normals, mu)]
    want = [(N, n, 3), (N, n, 3, k), (N, n, 3, 3), (N, n, 3), (N,)]
    for name, a, shape in zip(("f_Cg", "centre_maps", "grams", "normals", "mu"), arrays,
                              want, strict=True):
        if a.shape != shape:  # (the C loop reads these sizes: never past an array's end)
            raise ValueError(f"compiled_face_coefficients: {name} has shape {a.shape}, "
                             f"expected {shape} for N = {N}, n = {n} contacts, k = {k}")
    lib = cone_library()
    if lib is None:
        return None
    d = int(n_dirs)
    alpha, beta, kappa = np.empty((N, n * d)), np.empty((N, n * d, k)), np.empty((N, n * d))
    if N and n:
        lib.dmgrasp_polyhedral_faces(N, n, k, d, int(inner), float(delta),
                                     *[address(a) for a in arrays], address(alpha),
                                     address(beta), address(kappa))
    return alpha, beta, kappa


def exact_tangent_angles(centres, grams, normals, mu, count: int = 2) -> np.ndarray:
    """:func:`tangent_angles` computed by ``cone.c`` (the candidates of
    :func:`exact_spatial_margins`), (..., count) [rad]; without a C compiler, or for more
    than 8 angles, :func:`tangent_angles`."""
    lib = cone_library()
    if lib is None or np.size(centres) == 0 or count > 8:
        return tangent_angles(centres, grams, normals, mu, count)
    shape, ptrs, keep = _cone_inputs(centres, grams, normals, mu)
    out = np.empty((len(keep[0]), count))
    lib.dmgrasp_tangent_angles(len(out), *ptrs, count, address(out))
    return out.reshape(shape + (count,))


def sampled_tangent_angles(centres, grams, normals, mu, count: int = 2) -> np.ndarray:
    """Start angles for tracked tangency points, (..., count) [rad]: among the values of
    h at the 24 fixed angles, the lowest first, then the lowest sampled local minima (not
    larger than either circular neighbour), the lowest repeated where there are fewer.
    Not a test (a dip between samples is missed): the interior-point first passes' cheap
    refresh, whose points the exact test checks afterwards.  Compiled (``cone.c``) or numpy,
    the same comparisons."""
    lib = cone_library()
    if lib is not None and np.size(centres) and count <= 8:
        shape, ptrs, keep = _cone_inputs(centres, grams, normals, mu)
        angles = np.empty((len(keep[0]), count))
        lib.dmgrasp_sampled_angles(len(angles), *ptrs, count, address(angles))
        return angles.reshape(shape + (count,))
    cl, Gl = local_frame(np.asarray(centres, float), np.asarray(grams, float), normals)
    mu_b = np.broadcast_to(np.asarray(mu, dtype=float), cl.shape[:-1])
    v = margin_function(np.broadcast_to(FIXED_ANGLES, cl.shape[:-1] + (24,)), cl, Gl, mu_b)
    is_min = (v <= np.roll(v, 1, axis=-1)) & (v <= np.roll(v, -1, axis=-1))
    # the lowest sample, the first of equals; a NaN value is never the lowest (C: v[j] <
    # v[jmin] is false), and a NaN first sample stays the choice
    first = np.where(np.isnan(v[..., 0]), 0,
                     np.argmin(np.where(np.isnan(v), np.inf, v), axis=-1))
    out = [first]
    taken = np.zeros(v.shape, bool)
    for _ in range(1, count):
        np.put_along_axis(taken, out[-1][..., None], True, -1)
        valid = is_min & ~taken
        best = np.argmin(np.where(valid, v, np.inf), axis=-1)
        out.append(np.where(valid.any(axis=-1), best, first))
    return np.stack(out, axis=-1) * (2 * np.pi / 24)


def tangent_angles(centres, grams, normals, mu, count: int = 2) -> np.ndarray:
    """The ``count`` lowest local minima of h(φ) (the tangency points of the ellipsoid
    with the cone, angles in the basis of :func:`tangent_basis`) per contact, (..., count)
    [rad]; the global minimizer first, repeated where h has fewer local minima."""
    _, cand, vals = _stationary(centres, grams, normals, mu)
    cl, Gl = local_frame(np.asarray(centres, float), np.asarray(grams, float), normals)
    mu_b = np.broadcast_to(np.asarray(mu, dtype=float), cl.shape[:-1])
    d = 1e-4
    is_min = (margin_function(cand + d, cl, Gl, mu_b) >= vals) & \
        (margin_function(cand - d, cl, Gl, mu_b) >= vals)
    score = np.where(is_min, vals, np.inf)
    j = np.argmin(vals, axis=-1)  # the global minimizer is always a local minimum
    out = [np.take_along_axis(cand, j[..., None], -1)[..., 0]]
    for _ in range(1, count):
        distinct = np.ones(cand.shape, bool)
        for t in out:
            distinct &= np.abs(np.angle(np.exp(1j * (cand - t[..., None])))) > 1e-3
        sc = np.where(distinct, score, np.inf)
        jj = np.argmin(sc, axis=-1)
        found = np.isfinite(np.take_along_axis(sc, jj[..., None], -1)[..., 0])
        out.append(np.where(found, np.take_along_axis(cand, jj[..., None], -1)[..., 0],
                            out[0]))
    return np.mod(np.stack(out, axis=-1), 2 * np.pi)


def _trig_rows(phi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(1, cos φ, sin φ, cos²φ, cos φ sin φ, sin²φ) at angles phi (..., S) → (..., S, 6),
    and cos φ, sin φ: Q(φ) = rows · w with the weights w of :func:`_q_weights`."""
    co, si = np.cos(phi), np.sin(phi)
    return np.stack([np.ones_like(co), co, si, co * co, co * si, si * si], axis=-1), co, si


_Q_ENTRIES = np.array([0, 1, 2, 4, 5, 8])  # G_nn, G_n1, G_n2, G_11, G_12, G_22 (row-major)
_Q_SCALES = np.array([1.0, -2.0, -2.0, 1.0, 2.0, 1.0])


def _q_weights(Gl, mu) -> np.ndarray:
    """The weights (..., 6) of Q(φ) = a(φ)ᵀ G a(φ) (:func:`margin_function`) on
    :func:`_trig_rows`: (μ² G_nn, −2μ G_n1, −2μ G_n2, G_11, 2 G_12, G_22) (the scales by
    ±2 are exact, so the products are those of the formula as written)."""
    w = Gl.reshape(Gl.shape[:-2] + (9,))[..., _Q_ENTRIES] * _Q_SCALES
    w[..., 0] *= mu * mu
    w[..., 1:3] *= mu[..., None]
    return w


def _stationary_maps():
    """Constant maps of :func:`_stationary` at the 16 sample angles φ_j: Q = w·A, Q' = w·A',
    the linear part c₁ sin φ − c₂ cos φ = (c₁, c₂)·C, and the map of the 16 samples of the
    stationarity polynomial to its coefficients in t = tan(φ/2) (the discrete Fourier
    transform, exact for degree 4, followed by the half-angle substitution)."""
    rows, co, si = _trig_rows(_PHI_FFT)
    d_rows = np.stack([np.zeros_like(co), -si, co, -2 * co * si, co * co - si * si,
                       2 * si * co], axis=-1)
    ks = np.arange(-4, 5)
    dft = np.exp(-2j * np.pi * np.outer(np.arange(len(_PHI_FFT)), ks) / len(_PHI_FFT))
    to_t = ((dft @ _T_HALF_ANGLE) / len(_PHI_FFT)).real
    fixed, fco, fsi = _trig_rows(FIXED_ANGLES)
    return rows.T, d_rows.T, np.stack([si, -co]), to_t, fixed.T, fco, fsi


_Q16, _DQ16, _LIN16, _TO_T, _Q_FIXED, _CO_FIXED, _SI_FIXED = _stationary_maps()
_SUB_ROWS, _SUB_COLS = np.arange(1, 8), np.arange(7)  # the companion matrix's subdiagonal
# the same maps for check.c, in its layout (Q16, DQ16, LIN16, TO_T, Q_FIXED, cos, sin)
_CHECK_MAPS = np.ascontiguousarray(np.concatenate(
    [a.ravel() for a in (_Q16, _DQ16, _LIN16, _TO_T, _Q_FIXED, _CO_FIXED, _SI_FIXED)]))


def _free_angles(centres, grams, normals, mu):
    """The local frame's centres c_l (..., 3), the weights w (..., 6) of Q (:func:`_q_weights`),
    μ broadcast (...) and the free candidate angles (..., 9) [rad]: the real parts of the
    roots of the stationarity polynomial (companion-matrix eigenvalues), then the minimizer
    of the linear part."""
    centres, grams = np.asarray(centres, float), np.asarray(grams, float)
    shape = np.asarray(normals).shape[:-1]
    mu = np.broadcast_to(np.asarray(mu, dtype=float), shape)
    cl, Gl = local_frame(centres, grams, normals)
    w = _q_weights(Gl, mu)
    # the stationarity polynomial 4 (c₁ sin φ − c₂ cos φ)² Q − Q'² sampled at 16 angles,
    # then its coefficients in t (ascending, degree 8)
    lin = cl[..., 1:] @ _LIN16
    coef = (4 * lin * lin * (w @ _Q16) - (w @ _DQ16) ** 2) @ _TO_T
    scale = np.abs(coef).max(axis=-1, keepdims=True)
    coef = coef / np.where(scale > 0, scale, 1.0)
    lead = coef[..., 8]
    lead = np.where(np.abs(lead) < 1e-12, np.where(lead < 0, -1e-12, 1e-12), lead)
    comp = np.zeros(shape + (8, 8))
    comp[..., 0, :] = -coef[..., 7::-1] / lead[..., None]
    comp[..., _SUB_ROWS, _SUB_COLS] = 1.0
    roots = np.linalg.eigvals(comp) if comp.size else np.zeros(shape + (8,))
    free = np.concatenate([2 * np.arctan(roots.real),
                           np.arctan2(cl[..., 2], cl[..., 1])[..., None]], axis=-1)
    return cl, w, mu, free


def _stationary(centres, grams, normals, mu):
    """Margins (..., n), candidate angles (..., C) and h·√(1+μ²) at them: the free angles
    of :func:`_free_angles`, the 24 fixed angles (the margins alone:
    :func:`spatial_margins`)."""
    cl, w, mu, free = _free_angles(centres, grams, normals, mu)
    shape = mu.shape
    rows, co, si = _trig_rows(free)
    fixed = shape + (len(FIXED_ANGLES),)
    # the candidates: the roots, the fixed angles, the linear part's minimizer
    cand = np.concatenate([free[..., :8], np.broadcast_to(FIXED_ANGLES, fixed), free[..., 8:]],
                          axis=-1)
    Qf = (rows @ w[..., None])[..., 0]
    Q = np.concatenate([Qf[..., :8], w @ _Q_FIXED, Qf[..., 8:]], axis=-1)
    co = np.concatenate([co[..., :8], np.broadcast_to(_CO_FIXED, fixed), co[..., 8:]], axis=-1)
    si = np.concatenate([si[..., :8], np.broadcast_to(_SI_FIXED, fixed), si[..., 8:]], axis=-1)
    vals = (mu * cl[..., 0])[..., None] - cl[..., 1:2] * co - cl[..., 2:3] * si \
        - np.sqrt(np.maximum(Q, 0.0))
    return vals.min(axis=-1) / np.sqrt(1 + mu**2), cand, vals


def s_lemma(centres, grams, normals, mu, iterations: int = 100):
    """S-lemma form of E ⊂ K (module docstring): (ψ_max, λ*, nappe) per contact.

    ψ_max [N²] = max over admissible λ of ψ(λ); nappe [N] = nᵀc − ‖Lᵀn‖.  E ⊂ K iff
    ψ_max ≥ 0 and nappe ≥ 0.  The maximizer solves the monotone equation
    Σ_j w_j²/(ν_j + λ)² = 1 (bisection on a bracket, then the safeguarded iterate).
    """
    c = np.asarray(centres, float)
    n = np.asarray(normals, float)
    shape = n.shape[:-1]
    mu = np.broadcast_to(np.asarray(mu, dtype=float), shape)
    L = sym_sqrt(np.asarray(grams, float))
    Qm = (1 + mu[..., None, None] ** 2) * n[..., :, None] * n[..., None, :] - np.eye(3)
    C = np.swapaxes(L, -1, -2) @ Qm @ L
    nu, V = np.linalg.eigh(0.5 * (C + np.swapaxes(C, -1, -2)))
    w = np.einsum("...ji,...kj,...kl,...l->...i", V, L, Qm, c)
    alpha = np.einsum("...i,...ij,...j->...", c, Qm, c)
    lo = np.maximum(0.0, -nu[..., 0])
    scale = np.abs(nu).max(axis=-1) + np.abs(w).max(axis=-1) + abs(alpha).max() + 1.0
    hi = lo + 2 * (np.abs(w).sum(axis=-1) + scale)
    a, b = lo.copy(), hi.copy()

    def dpsi(lam):  # −1 + Σ w²/(ν+λ)², decreasing in λ
        with np.errstate(divide="ignore", invalid="ignore"):
            return -1.0 + np.sum(w**2 / (nu + lam[..., None]) ** 2, axis=-1)

    for _ in range(iterations):  # bisection: dψ(a) ≥ 0 ≥ dψ(b), or the maximum is at lo
        mid = 0.5 * (a + b)
        pos = dpsi(mid) > 0
        a, b = np.where(pos, mid, a), np.where(pos, b, mid)
    lam = np.where(dpsi(lo + 1e-300) <= 0, lo, 0.5 * (a + b))
    with np.errstate(divide="ignore", invalid="ignore"):
        psi = alpha - lam - np.sum(np.where(w == 0, 0.0, w**2 / (nu + lam[..., None])), -1)
    nappe = np.einsum("...i,...i->...", n, c) - np.linalg.norm(
        np.einsum("...ji,...j->...i", L, n), axis=-1)
    return psi, lam, nappe
