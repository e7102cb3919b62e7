"""Joint coordinates of a hand as it is built: rigid linear couplings q = q₀ + S θ.

A hand's free joints (after the locked ones are fixed, :class:`planner.model.hand.Hand`)
have angles q ∈ R^{n_q}.  Rigid couplings C q = c — from MJCF ``<equality joint>``
elements or a spec's ``[[couplings]]`` table — leave n_θ = n_q − rank C independent
coordinates θ.  One joint per coupling is *dependent* (a pivot of C); the others are the
independent coordinates, so θ are joint angles a user can read: S has the identity in the
rows of the independent joints, and q₀ is zero there (docs/method.md, "Hands as they are
built").  The dynamics in θ are M_θ = Sᵀ M_F S, g_θ = Sᵀ g_F, J_θ = J_CF S.

The joint limits of a dependent joint bound the independent coordinates it follows; where a
dependent joint follows one independent coordinate (every coupling of two joints, as in
tendon-coupled finger joints), its limits narrow that coordinate's interval exactly
(:meth:`Coordinates.bounds`); otherwise they are checked after the inverse kinematics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.errors import ModelFileError

RANK_TOL = 1e-12  # a coupling row whose remaining coefficients are below this is dependent


@dataclass(frozen=True)
class Coupling:
    """One rigid linear coupling Σ_j c_j q(joints[j]) = offset.

    joints: joint names; coefficients: c_j (any unit, e.g. the moment arms of a tendon
    [m]); offset: the constant, in the unit of Σ c_j q_j (rad when the c_j are
    dimensionless); source: where it was read (e.g. "couplings[0]" or
    "MJCF equality 'FFJ0_FFJ1'"), for messages.
    """

    joints: tuple[str, ...]
    coefficients: tuple[float, ...]
    offset: float = 0.0
    source: str = ""


@dataclass(frozen=True)
class Coordinates:
    """q = q₀ + S θ over the free joints of a hand (module docstring).

    joints: names of q (n_q), hand order; independent: names of θ (n_θ), a subsequence of
    ``joints``; dependent: the others; S (n_q × n_θ) [-]; q0 (n_q,) [rad];
    couplings: the couplings it was built from.  ``identity`` when there is no coupling
    (θ = q, S = I).
    """

    joints: tuple[str, ...]
    independent: tuple[str, ...]
    S: np.ndarray
    q0: np.ndarray
    couplings: tuple[Coupling, ...] = ()

    @property
    def identity(self) -> bool:
        return not self.couplings

    @property
    def dependent(self) -> tuple[str, ...]:
        return tuple(j for j in self.joints if j not in self.independent)

    @property
    def n_q(self) -> int:
        return len(self.joints)

    @property
    def n_theta(self) -> int:
        return len(self.independent)

    def q(self, theta: np.ndarray) -> np.ndarray:
        """Joint angles q (n_q,) [rad] of the independent coordinates θ (n_θ,)."""
        if self.identity:
            return np.asarray(theta, dtype=float)
        return self.q0 + self.S @ np.asarray(theta, dtype=float)

    def theta(self, q: np.ndarray) -> np.ndarray:
        """The independent coordinates θ of joint angles q (their independent entries)."""
        idx = [self.joints.index(j) for j in self.independent]
        return np.asarray(q, dtype=float)[idx]

    def residuals(self, q: np.ndarray) -> np.ndarray:
        """Σ_j c_j q_j − offset of every coupling at joint angles q (0 when satisfied)."""
        q = np.asarray(q, dtype=float)
        return np.array([sum(c * q[self.joints.index(j)]
                             for j, c in zip(cp.joints, cp.coefficients, strict=True))
                         - cp.offset for cp in self.couplings])

    def bounds(self, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Interval bounds of θ (n_θ,) from the joint limits of q (n_q,) [rad]: an
        independent joint's own limits, narrowed by every dependent joint that follows
        that coordinate alone (q_d = q0_d + s θ_i)."""
        lo = np.array([lower[self.joints.index(j)] for j in self.independent], dtype=float)
        hi = np.array([upper[self.joints.index(j)] for j in self.independent], dtype=float)
        for d, row in enumerate(self.S):
            nz = np.flatnonzero(row)
            if len(nz) != 1 or self.joints[d] in self.independent:
                continue
            i, s = int(nz[0]), float(row[nz[0]])
            a, b = (lower[d] - self.q0[d]) / s, (upper[d] - self.q0[d]) / s
            lo[i], hi[i] = max(lo[i], min(a, b)), min(hi[i], max(a, b))
        return lo, hi

    def single_follower(self) -> bool:
        """True when every dependent joint follows one independent coordinate (then
        :meth:`bounds` is exact: θ within it ⇔ every joint within its limits)."""
        return all(np.count_nonzero(row) <= 1 for row in self.S)


def identity_coordinates(joints: tuple[str, ...]) -> Coordinates:
    """θ = q over ``joints``."""
    n = len(joints)
    return Coordinates(tuple(joints), tuple(joints), np.eye(n), np.zeros(n))


def coordinates(joints: tuple[str, ...], couplings: tuple[Coupling, ...],
                prefer_dependent: frozenset[str] = frozenset(), file: str = "") -> Coordinates:
    """The coordinates q = q₀ + S θ of ``joints`` under ``couplings`` (module docstring).

    Each coupling makes one joint dependent, chosen by Gauss–Jordan elimination over the
    couplings in order: the first joint of the coupling (in its own order) that is in
    ``prefer_dependent`` (e.g. the joints without an actuator), else its first joint with a
    non-zero remaining coefficient.

    Raises
    ------
    ModelFileError
        A coupling names a joint that is not free, repeats the others (rank), or
        contradicts them; naming ``file`` and the coupling's source.
    """
    if not couplings:
        return identity_coordinates(joints)
    where = f"{file}: " if file else ""
    n = len(joints)
    rows, rhs = [], []
    for cp in couplings:
        row = np.zeros(n)
        for j, coef in zip(cp.joints, cp.coefficients, strict=True):
            if j not in joints:
                raise ModelFileError(
                    f"{where}{cp.source} couples joint {j!r}, which is not a free joint of the "
                    f"hand (locked, fixed or unknown); free joints: {', '.join(joints)}")
            row[joints.index(j)] += coef
        rows.append(row)
        rhs.append(cp.offset)
    C, c = np.array(rows), np.array(rhs, dtype=float)
    pivots: list[int] = []
    for r, cp in enumerate(couplings):
        scale = np.abs(C[r]).max()
        order = [joints.index(j) for j in cp.joints]
        cands = [i for i in order if abs(C[r, i]) > RANK_TOL * max(scale, 1.0)
                 and i not in pivots]
        if not cands:
            kind = "contradicts" if abs(c[r]) > RANK_TOL else "repeats"
            raise ModelFileError(f"{where}{cp.source} {kind} the couplings before it (the "
                                 "coupling rows are linearly dependent); remove it")
        preferred = [i for i in cands if joints[i] in prefer_dependent]
        p = (preferred or cands)[0]
        C[r], c[r] = C[r] / C[r, p], c[r] / C[r, p]
        for o in range(len(couplings)):
            if o != r and C[o, p] != 0.0:
                c[o] -= C[o, p] * c[r]
                C[o] -= C[o, p] * C[r]
        pivots.append(p)
    free = [i for i in range(n) if i not in pivots]
    S = np.zeros((n, len(free)))
    q0 = np.zeros(n)
    for col, i in enumerate(free):
        S[i, col] = 1.0
    for r, p in enumerate(pivots):  # q_p = c_r − Σ_free C[r, i] θ_i
        S[p] = -C[r, free]
        q0[p] = c[r]
    return Coordinates(tuple(joints), tuple(joints[i] for i in free), S, q0, tuple(couplings))
