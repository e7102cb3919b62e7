"""Contact models of a fingertip: the point contact with Coulomb friction and two
soft-finger models (spatial hands).

A **point contact** transmits a force f (3 components) in the circular friction cone
‖f_t‖ ≤ μ f_n.  A **soft-finger contact** transmits f and a moment m about the contact
normal n, and — because the patch sticks — also constrains the relative rotation about n:
D_B gains the row [0, nᵀ] and J_CF the row nᵀ J_ω of the distal link (docs/method.md,
"Beyond the paper — Soft-finger contacts").  Its friction cone, with the torsional
friction coefficient γ [m] (e.g. a fraction of the contact patch radius):

* ``soft-linear``:   ‖f_t‖ ≤ μ f_n  and  |m| ≤ γ f_n  (the intersection of a circular cone
  and a wedge);
* ``soft-elliptic``: ‖f_t‖²/μ² + m²/γ² ≤ f_n²  (a quadratic cone in the 4-D space (f, m)).

γ = 0 is the point contact: a patch that transmits no moment about its normal does not
constrain the rotation about it either, so ``soft-linear:0`` and ``soft-elliptic:0`` are
parsed as ``point`` (the dynamics of a soft contact with γ > 0 keep the extra row whatever
γ is; as γ → 0⁺ their friction set shrinks to nothing, it does not tend to the point
contact's).

One syntax everywhere (spec files' ``contact`` field per finger, ``--contact`` of the CLI,
the study files' ``contact``): ``point``, ``soft-linear:GAMMA`` or ``soft-elliptic:GAMMA``
with GAMMA in metres, parsed by :func:`parse_contact`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, cast

from planner.errors import InvalidInputError
from planner.options import parse_number, show

ContactKind = Literal["point", "soft-linear", "soft-elliptic"]
CONTACT_KINDS: tuple[str, ...] = ("point", "soft-linear", "soft-elliptic")
CODES = {"point": 0, "soft-linear": 1, "soft-elliptic": 2}  # GraspMatrices.contact_model
GAMMA_MAX = 1.0  # largest accepted torsional friction coefficient [m]
GAMMA_MIN = 1e-6  # smallest positive one [m] (a 1 µm patch; below, the moment rows of the
# soft cone scale as 1/γ and the 4-D tests lose all precision — use 0, the point contact)
SYNTAX = "point, soft-linear:GAMMA or soft-elliptic:GAMMA (GAMMA in m, e.g. soft-linear:0.005)"


@dataclass(frozen=True)
class ContactModel:
    """A fingertip contact model (module docstring).

    kind: "point", "soft-linear" or "soft-elliptic"; gamma: torsional friction coefficient
    γ [m] (0 for the point contact).
    """

    kind: ContactKind = "point"
    gamma: float = 0.0

    @property
    def soft(self) -> bool:
        """True for a soft-finger contact (it transmits a moment about the normal)."""
        return self.kind != "point"

    @property
    def rows(self) -> int:
        """Rows of the contact in D_B and J_CF (spatial): 3 point, 4 soft."""
        return 4 if self.soft else 3

    @property
    def code(self) -> int:
        """0 point, 1 soft-linear, 2 soft-elliptic (the numeric tag of the matrices)."""
        return CODES[self.kind]

    def __str__(self) -> str:
        return self.kind if not self.soft else f"{self.kind}:{self.gamma:g}"


POINT = ContactModel()


def parse_contact(field: str, value) -> ContactModel:
    """``point`` | ``soft-linear:GAMMA`` | ``soft-elliptic:GAMMA`` (GAMMA [m] in [0, 1]) →
    :class:`ContactModel`; γ = 0 gives the point contact (module docstring).

    Raises
    ------
    InvalidInputError
        Naming ``field``, the value and the syntax, e.g. ``--contact must be point,
        soft-linear:GAMMA or soft-elliptic:GAMMA (GAMMA in m, ...); got 'soft:1'``.
    """
    if isinstance(value, ContactModel):
        return value
    if not isinstance(value, str) or not value.strip():
        raise InvalidInputError(f"{field} must be {SYNTAX}; got {show(value)}")
    text = value.strip().lower()
    if text == "point":
        return POINT
    kind, sep, gamma = text.partition(":")
    if kind not in CONTACT_KINDS[1:] or not sep:
        hint = (f"; give the torsional friction coefficient, e.g. {kind}:0.005"
                if kind in CONTACT_KINDS[1:] else "")
        raise InvalidInputError(f"{field} must be {SYNTAX}; got {show(value)}{hint}")
    try:
        g = float(gamma)
    except ValueError:
        raise InvalidInputError(f"{field}: the torsional friction coefficient GAMMA of "
                                f"{show(value)} must be a number in m, e.g. {kind}:0.005"
                                ) from None
    if g < 0:
        raise InvalidInputError(f"{field}: the torsional friction coefficient γ must be ≥ 0 m "
                                f"(0 is the point contact), got {show(value)}; e.g. "
                                f"{kind}:0.005")
    g = parse_number(f"{field} γ", g, lo=0.0, hi=GAMMA_MAX, unit="m")
    if 0.0 < g < GAMMA_MIN:
        raise InvalidInputError(f"{field}: the torsional friction coefficient γ = {g:g} m "
                                f"is below {GAMMA_MIN:g} m, where the soft cone carries no "
                                f"moment worth modelling; use 0 (point) or γ ≥ {GAMMA_MIN:g} "
                                f"m, e.g. {kind}:0.005")
    return POINT if g == 0.0 else ContactModel(cast(ContactKind, kind), g)  # kind checked above
