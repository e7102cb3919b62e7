"""Option types and the one set of parsers shared by the API, the CLI and the study files.

Every value that enters dmgrasp from outside — a gravity case, a friction safety factor,
an objective, a solver name, a number with a physical range — is parsed here, once, at the
boundary.  A value that cannot mean what it says raises
:class:`~planner.errors.InvalidInputError` with one line naming the field, the value and
the fix; inside the package the parsed values are trusted.

Physical ranges (SI): |gravity| ≤ 10³ m/s²; friction coefficient μ ∈ (0, 100]; masses,
lengths, torques within 10⁻⁹ … 10⁶ of their SI unit and moments of inertia within
10⁻²⁷ … 10¹⁸ kg·m² (a mass times a length squared, both in range; a motor's rotor inertia
is ~10⁻¹⁰ kg·m²) — spec files and URDFs, :mod:`planner.model`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, cast, get_args

import numpy as np

from planner.errors import InvalidInputError

Objective = Literal["wbar", "wG"]
SolverName = Literal["auto", "ipm", "ipopt", "sqpmethod"]
# inside the searches (not user input): what an NLP maximizes or minimizes (η; the centre
# problem's common margin), the NLP form of soft-elliptic contacts, the interior-point loop
NLPObjective = Literal["wbar", "wG", "eta", "centre"]
NLPForm = Literal["lifted", "tangency"]
IPMLoop = Literal["auto", "c", "numpy"]
Method = Literal["basis", "full"]
FrictionCheck = Literal["exact", "scan"]
GravityName = Literal["none", "down", "up"]
# capability sets (planner.capability): the part of the set, the torque set, the engine
# and the ellipsoid compared
Part = Literal["full", "translational", "rotational"]
TorqueSet = Literal["box", "ball"]
Engine = Literal["auto", "double-description", "support-lp", "pycapacity"]
Compare = Literal["basis", "full", "none"]

G0 = 9.81  # standard gravity [m/s²] of "down" / "up"
G_MAX = 1e3  # largest accepted gravity magnitude [m/s²]
MU_MAX = 100.0
SI_MIN, SI_MAX = 1e-9, 1e6  # accepted magnitudes of masses, lengths, torques (SI units)
# moments of inertia [kg·m²]: a mass times a length squared, both within [SI_MIN, SI_MAX]
INERTIA_MIN, INERTIA_MAX = SI_MIN**3, SI_MAX**3
# largest accepted angle [deg]: ten turns; beyond it an angle is a typo or radians taken for
# degrees (the spec files use the same bound, planner.model.spec.ANGLE_MAX_DEG)
ANGLE_MAX_DEG = 3600.0


def show(value, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (error messages stay one short line)."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def choices(literal) -> tuple[str, ...]:
    """The values of a ``Literal`` option type."""
    return tuple(get_args(literal))


def parse_choice(field: str, value, literal) -> str:
    """``value`` as one of the strings of ``literal`` (exact spelling)."""
    allowed = choices(literal)
    if not isinstance(value, str) or value not in allowed:
        raise InvalidInputError(f"{field} must be one of {', '.join(allowed)}; got {show(value)}")
    return value


def parse_number(field: str, value, *, lo: float | None = None, hi: float | None = None,
                 lo_open: bool = False, hi_open: bool = False, integer: bool = False,
                 unit: str = "") -> float:
    """A finite number (an int if ``integer``) within [lo, hi] (open ends as flagged)."""
    u = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        if isinstance(value, str):
            try:
                float(value)
            except ValueError:
                raise InvalidInputError(f"{field} must be a number{u}, got {show(value)}") from None
        else:
            raise InvalidInputError(f"{field} must be a number{u}, got {show(value)}")
    try:
        v = float(value)
    except OverflowError:  # an int beyond the float range
        v = math.inf
    if not math.isfinite(v):
        raise InvalidInputError(f"{field} must be a finite number{u}, got {show(value)}")
    if integer and v != int(v):
        raise InvalidInputError(f"{field} must be an integer, got {show(value)}")
    rng = _range_text(lo, hi, lo_open, hi_open)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise InvalidInputError(f"{field} must lie in {rng}{u}, got {show(value)}")
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise InvalidInputError(f"{field} must lie in {rng}{u}, got {show(value)}")
    return int(v) if integer else v


def _range_text(lo, hi, lo_open, hi_open) -> str:
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    a = "-inf" if lo is None else f"{lo:g}"
    b = "inf" if hi is None else f"{hi:g}"
    return f"{left}{a}, {b}{right}"


def parse_fraction(field: str, value) -> float:
    """A fraction in [0, 1) (e.g. a friction safety factor)."""
    return parse_number(field, value, lo=0.0, hi=1.0, hi_open=True)


def parse_count(field: str, value, *, lo: int = 1, hi: int = 10**9) -> int:
    """An integer in [lo, hi] (a count: seeds, grid points, chunk size, ...); 2.0 is 2,
    0.5 is refused."""
    return int(parse_number(field, value, lo=lo, hi=hi, integer=True))


def parse_mu(field: str, value) -> float:
    """A Coulomb friction coefficient μ ∈ (0, 100] [-]."""
    return parse_number(field, value, lo=0.0, lo_open=True, hi=MU_MAX)


def parse_si(field: str, value, unit: str = "", *, zero: bool = False,
             lo: float = SI_MIN, hi: float = SI_MAX) -> float:
    """A physical magnitude (mass, length, torque, ratio, ...) within [lo, hi] of its SI
    ``unit`` (default [SI_MIN, SI_MAX]); ``zero`` also admits exactly 0 (a massless link, a
    point pad)."""
    v = parse_number(field, value, unit=unit)
    if zero and v == 0.0:
        return 0.0
    if not lo <= v <= hi:
        rng = f"{'0 or ' if zero else ''}[{lo:g}, {hi:g}]"
        fix = f"; give it in SI units ({unit})" if unit else ""
        raise InvalidInputError(f"{field} must lie in {rng}{' ' + unit if unit else ''}, got "
                                f"{show(value)}{fix}")
    return v


def parse_inertia(field: str, value, *, zero: bool = False) -> float:
    """A moment of inertia [kg·m²] within [INERTIA_MIN, INERTIA_MAX] (mass × length² with
    both in their SI range; ``zero``: or exactly 0)."""
    return parse_si(field, value, "kg·m²", zero=zero, lo=INERTIA_MIN, hi=INERTIA_MAX)


def parse_duration(field: str, value, *, lo: float = 1e-6, hi: float = 1e6) -> float:
    """A duration [s] within [lo, hi] (default [10⁻⁶, 10⁶] s: a microsecond to eleven and a
    half days, the motions a hand can carry out and time)."""
    v = parse_number(field, value, unit="s")
    if not lo <= v <= hi:
        raise InvalidInputError(f"{field} must lie in [{lo:g}, {hi:g}] s, got {show(value)}; "
                                "give it in seconds")
    return v


def parse_coordinate(field: str, value, unit: str = "m") -> float:
    """A finite coordinate (position component, bound) with |x| ≤ SI_MAX."""
    return parse_number(field, value, lo=-SI_MAX, hi=SI_MAX, unit=unit)


def parse_angle_deg(field: str, value) -> float:
    """An angle [deg] within ±ANGLE_MAX_DEG (an object orientation, a swept angle)."""
    v = parse_number(field, value, unit="deg")
    if abs(v) > ANGLE_MAX_DEG:
        raise InvalidInputError(f"{field} must be an angle within ±{ANGLE_MAX_DEG:g} deg, got "
                                f"{show(value)}; give it in degrees")
    return v


def parse_text(field: str, value, *, empty: bool = True) -> str:
    """A string (``empty``: "" is allowed)."""
    if not isinstance(value, str) or (not empty and not value):
        raise InvalidInputError(f"{field} must be a {'' if empty else 'non-empty '}string, got "
                                f"{show(value)}")
    return value


def parse_vector(field: str, value, size: int | Sequence[int], unit: str = "") -> np.ndarray:
    """A vector of finite numbers with one of the allowed sizes."""
    sizes = (size,) if isinstance(size, int) else tuple(size)
    want = " or ".join(str(s) for s in sizes)
    if isinstance(value, str):
        value = [x for x in value.replace(",", " ").split()]
    if isinstance(value, (dict, set)) or not isinstance(value, (Sequence, np.ndarray)):
        raise InvalidInputError(f"{field} must be {want} numbers, got {show(value)}")
    out = [parse_number(f"{field}[{i}]", x, unit=unit) for i, x in enumerate(value)]
    if len(out) not in sizes:
        raise InvalidInputError(f"{field} must have {want} components, got {len(out)}")
    return np.array(out, dtype=float)


def parse_gravity(value, *, planar: bool, up, field: str = "gravity") -> np.ndarray:
    """A gravity case → the gravity acceleration vector a_g [m/s²] (3,), world frame.

    ``value``: "none", "down" (−9.81 m/s² along the spec's ``up``), "up" (inverted), or a
    vector [m/s²] — 2 (planar) or 3 components, as a sequence or a "gx,gy[,gz]" string.
    A planar hand takes gravity in its x–y plane only; |a_g| ≤ 10³ m/s².
    """
    up = np.asarray(up, dtype=float)
    if isinstance(value, str) and value.strip().lower() in choices(GravityName):
        g = value.strip().lower()
        return {"none": np.zeros(3), "down": -G0 * up + 0.0, "up": G0 * up + 0.0}[g]
    if isinstance(value, str) and not any(ch.isdigit() for ch in value):
        raise InvalidInputError(f"{field} must be none, down, up or a vector gx,gy"
                                f"{'' if planar else ',gz'} in m/s²; got {show(value)}")
    v = parse_vector(field, value, (2, 3) if planar else 3, "m/s²")
    if v.size == 2:
        v = np.append(v, 0.0)
    if planar and v[2] != 0.0:
        raise InvalidInputError(f"{field}: a planar hand takes gravity in its x-y plane; "
                                f"set gz = 0 (got {v.tolist()})")
    big = float(np.abs(v).max())  # scaled norm: no overflow for components up to 1e308
    norm = big * float(np.linalg.norm(v / big)) if big > 0 else 0.0
    if norm > G_MAX:
        raise InvalidInputError(f"{field} has magnitude {norm:.3g} m/s², above "
                                f"{G_MAX:g} m/s²; give it in m/s²")
    return v + 0.0  # no negative zeros


def gravity_label(value) -> str:
    """A short label of a gravity case for tables ("none", "down", "up" or "gx,gy,gz")."""
    if isinstance(value, str):
        return value.strip().lower()
    return ",".join(f"{float(x):g}" for x in np.asarray(value, dtype=float).reshape(-1))


_PARSED: dict = {}  # SearchOptions.parse by its arguments (with their types)


@dataclass(frozen=True)
class SearchOptions:
    """Validated options of the searches (build with :meth:`parse`).

    objective: "wbar" (maximize w̄_G) or "wG" (the unpenalized w_G).
    friction_safety: μ is shrunk to μ (1 − safety) in every friction test [-], [0, 1).
    min_margin: minimum signed friction margin δ of every contact [N], ≥ 0.
    solver: "auto" (the default: the interior-point method, its loop in C; without a C
        compiler its numpy loop for batches of at least 16 local solves and CasADi's
        sqpmethod for smaller planar ones), "ipm", "ipopt" (the reference) or
        "sqpmethod"; every solver point is certified.
    n_starts: local solves per configuration from the best feasible starts.
    n_random_directions: pseudo-random lines through the internal-force space for starts.
    """

    objective: Objective = "wbar"
    friction_safety: float = 0.0
    min_margin: float = 0.0
    solver: SolverName = "auto"
    n_starts: int = 3
    n_random_directions: int = 4

    @classmethod
    def parse(cls, objective="wbar", friction_safety=0.0, min_margin=0.0, solver="auto",
              n_starts=3, n_random_directions=4) -> SearchOptions:
        args = (objective, friction_safety, min_margin, solver, n_starts, n_random_directions)
        key = tuple((type(a), a) for a in args)  # 1 and True hash alike; their types do not
        try:
            return _PARSED[key]
        except TypeError:  # an unhashable value: parsed (and rejected) below
            return cls._parse(*args)
        except KeyError:
            out = cls._parse(*args)  # what fails to parse raises: never kept
            if len(_PARSED) >= 256:
                _PARSED.clear()
            _PARSED[key] = out
            return out

    @classmethod
    def _parse(cls, objective, friction_safety, min_margin, solver, n_starts,
               n_random_directions) -> SearchOptions:
        return cls(
            objective=cast(Objective, parse_choice("objective", objective, Objective)),
            friction_safety=parse_fraction("friction_safety", friction_safety),
            min_margin=parse_number("min_margin", min_margin, lo=0.0, hi=1e6, unit="N"),
            solver=cast(SolverName, parse_choice("solver", solver, SolverName)),
            n_starts=int(parse_number("n_starts", n_starts, lo=1, hi=50, integer=True)),
            n_random_directions=int(parse_number("n_random_directions", n_random_directions,
                                                 lo=0, hi=100, integer=True)),
        )
