"""The hand: a pinocchio model built from a URDF (or an MJCF file) and a validated spec.

Responsibilities: map the spec's joints to pinocchio's joint/velocity indices, set the
armature (reflected rotor inertia, rotor inertia × gear ratio²), place a frame at every pad
centre, and evaluate the finger dynamics the method needs at a configuration:

* ``M_F`` — joint-space inertia matrix incl. armature (pinocchio ``crba``)  [kg·m²]
* ``g_F`` — generalized gravity torques (pinocchio ``computeGeneralizedGravity``)  [N·m]
* pad-centre placements and their 6×n_q frame Jacobians, LOCAL_WORLD_ALIGNED.

All joint-space vectors returned here are ordered as in the spec (finger by finger,
proximal to distal), which is the order of τ, W_τ and the columns of J_CF.

MJCF hands (``mjcf = "hand.xml"``) are read by :mod:`planner.model.mjcf`; the gear, the
armature and the torque limits the MJCF gives fill the spec fields left out.  Per finger
the hand also carries its contact model (:attr:`Hand.contact_models`) and, when the spec
gives them, its torque-rate limits (:attr:`Hand.tau_rate_limits`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from planner.errors import InvalidInputError, ModelFileError
from planner.model import mjcf as mjcf_io
from planner.model.actuation import Actuation, joint_actuation
from planner.model.contacts import ContactModel
from planner.model.coordinates import Coordinates, Coupling, coordinates
from planner.model.rotations import rpy_matrix
from planner.model.spec import HandSpec, URDFPart, load_spec, spec_from_table
from planner.model.urdf import compose_urdf
from planner.options import INERTIA_MAX, SI_MAX, parse_number, parse_si, show

BUNDLED = ("paper-2f", "planar-3f", "trifinger", "allegro")


def models_root() -> Path:
    """Folder of the bundled models: the installed ``planner._models`` package data, or
    ``models/`` beside ``planner/`` when running from a source checkout."""
    try:
        root = Path(str(resources.files("planner._models")))
        if (root / BUNDLED[0] / "hand.toml").is_file():
            return root
    except ModuleNotFoundError:
        pass
    src = Path(__file__).resolve().parents[2] / "models"
    if (src / BUNDLED[0] / "hand.toml").is_file():
        return src
    raise ModelFileError("the bundled models are missing from this installation; reinstall "
                         "dmgrasp (pip install --force-reinstall dmgrasp)")


def bundled_models() -> dict[str, Path]:
    """Names of the bundled hand models and the paths of their spec files."""
    root = models_root()
    return {name: root / name / "hand.toml" for name in BUNDLED
            if (root / name / "hand.toml").is_file()}


def example_models() -> dict[str, Path]:
    """The example hands of ``models/examples/`` (name → spec file): shapes, soft-finger
    contacts and MJCF hands.  ``load_hand`` takes their names like the bundled ones."""
    root = models_root() / "examples"
    return {p.parent.name: p for p in sorted(root.glob("*/hand.toml"))}


def resolve_hand_path(hand: str | Path) -> Path:
    """A bundled model name, an example name or a spec path → the spec file path."""
    if not isinstance(hand, (str, Path)) or not str(hand).strip():
        raise InvalidInputError(f"hand must be a bundled model name, an example name or the "
                                f"path of a hand .toml, got {show(hand)}")
    models = bundled_models()
    if str(hand) in models:
        return models[str(hand)]
    p = Path(hand)
    if p.is_dir() and (p / "hand.toml").is_file():
        return p / "hand.toml"
    if p.is_file():
        return p
    examples = example_models()
    if str(hand) in examples:
        return examples[str(hand)]
    raise ModelFileError(
        f"unknown hand {str(hand)!r}: not a bundled model ({', '.join(models) or 'none'}), "
        f"not an example ({', '.join(examples) or 'none'}) and not an existing spec file"
    )


RCOND_MODEL = 1e-12  # smallest accepted eigenvalue ratio of a finger's M_F at q = 0


def _urdf_number(file: str, where: str, text, check) -> float:
    try:
        return check(where, float(text) if isinstance(text, str) else text)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, InvalidInputError):
            raise ModelFileError(f"{file}: {exc} (in the URDF)") from None
        raise ModelFileError(f"{file}: {where} must be a number, got {text!r}; fix the "
                             "URDF") from None


def check_urdf_inertials(path: Path) -> None:
    """Validate every joint ``<limit>`` (finite, lower ≤ upper) and every ``<inertial>`` of
    a URDF before pinocchio reads it (urdfdom would print C++ messages first).

    A link mass must be 0 (a massless link) or within [SI_MIN, SI_MAX] kg; the inertia
    entries must be finite with magnitudes ≤ INERTIA_MAX kg·m² and form a positive
    semidefinite matrix.  (The triangle inequality of the principal moments is not
    required: published URDFs, e.g. the Allegro hand's, violate it slightly.)

    Raises
    ------
    ModelFileError
        Naming the file, the link, the value and the fix.
    """
    import xml.etree.ElementTree as ET

    file = path.name
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ModelFileError(f"{file}: could not read the URDF ({exc}); fix the XML") from None
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if limit is None or joint.get("type") in ("fixed", "continuous", "floating"):
            continue
        name = joint.get("name", "?")
        bounds = [_urdf_number(file, f"joint {name!r} limit {k}", limit.get(k, "0"),
                               lambda f, v: parse_number(f, v, unit="rad or m"))
                  for k in ("lower", "upper")]
        if bounds[0] > bounds[1]:
            raise ModelFileError(f"{file}: joint {name!r} has limits lower {bounds[0]:g} > "
                                 f"upper {bounds[1]:g}; fix its <limit>")
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name", "?")
        mass = inertial.find("mass")
        if mass is None or mass.get("value") is None:
            raise ModelFileError(f"{file}: link {name!r} has an <inertial> without "
                                 "<mass value=...>; add the link mass [kg]")
        _urdf_number(file, f"link {name!r} mass", mass.get("value"),
                     lambda f, v: parse_si(f, v, "kg", zero=True))
        el = inertial.find("inertia")
        if el is None:
            continue
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        v = {k: _urdf_number(file, f"link {name!r} inertia {k}", el.get(k, "0"),
                             lambda f, x: parse_number(f, x, lo=-INERTIA_MAX, hi=INERTIA_MAX,
                                                       unit="kg·m²"))
             for k in keys}
        inertia = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]],
                            [v["ixz"], v["iyz"], v["izz"]]])
        ev = np.linalg.eigvalsh(inertia)
        if ev[0] < -1e-9 * max(abs(ev[-1]), 1e-30):
            raise ModelFileError(
                f"{file}: link {name!r} has an inertia that is not positive semidefinite "
                f"(principal moments {', '.join(f'{e:.3g}' for e in ev)} kg·m²); fix its "
                "<inertia> (moments ≥ 0)")


@dataclass(frozen=True)
class _Kinematics:
    """Fixed parts of a hand's evaluation methods: the neutral configuration of the
    model, the indices of the strict lower triangle of an n_v × n_v matrix, and whether
    the joints have springs."""

    neutral: np.ndarray
    lower: tuple[np.ndarray, np.ndarray]
    springs: bool


@dataclass(frozen=True)
class PlanarChain:
    """Geometry of a planar two-link finger extracted from the URDF at q = 0.

    Angles: link k's absolute angle is ``phi[k] + sign * (q_1 + ... + q_k)``.
    """

    base: np.ndarray  # first joint position, (2,) [m]
    lengths: tuple[float, float]  # [m]
    phi: tuple[float, float]  # zero-configuration angle offsets [rad]
    sign: float  # +1 if the joint axes are +z, -1 if -z


class Hand:
    """A multifingered hand loaded from a spec (see :func:`load_hand`).

    Coordinates (docs/method.md, "Hands as they are built"): the hand's free joints q —
    every finger's joints, finger by finger, then the ``shared_joints`` — after the locked
    joints are fixed (:attr:`locked`, out of the analysis); couplings leave the independent
    coordinates θ (:attr:`coordinates`: q = q₀ + S θ).  Every joint-space vector this class
    returns is in θ, finger by finger (:attr:`finger_slices`), the shared coordinates last:
    the order of the columns of J_CF.  Without couplings θ = q.

    Actuation (:attr:`actuation`): τ = A u, |u_j| ≤ u_max,j.  Hands with one actuator per
    joint and no coupling (:attr:`direct`) have W_τ = diag(:attr:`w_tau`) as in the paper;
    others enter the formulas through :attr:`transmission` B = Sᵀ A W_u.
    """

    def __init__(self, spec: HandSpec, model: pin.Model | None = None, compiled=None):
        full, self.mujoco = _load_model(spec, model, compiled)
        if self.mujoco is not None:
            spec = _with_mjcf_pads(spec, self.mujoco)
        self.spec = spec
        for j in [j for f in spec.fingers for j in f.joints] + list(spec.shared_joints):
            _joint_id(full, spec, j)
        self.locked = _locked_angles(spec, full)
        self.model = _lock(full, self.locked)
        model = self.model
        self.shared: tuple[str, ...] = spec.shared_joints
        self.q_joints: tuple[str, ...] = tuple(
            [j for f in spec.fingers for j in f.joints] + list(self.shared))
        self.joint_ids = [_joint_id(model, spec, j) for j in self.q_joints]
        self.v_idx = np.array([model.joints[j].idx_v for j in self.joint_ids], dtype=int)
        self.q_idx = np.array([model.joints[j].idx_q for j in self.joint_ids], dtype=int)
        self._identity_order = bool(np.array_equal(self.v_idx, np.arange(model.nv)))
        self.actuation, spec, arm = _drive(spec, self.mujoco, self.q_joints, model, self.v_idx)
        self.spec = spec
        armature = np.zeros(model.nv)
        armature[self.v_idx] = arm
        model.armature = armature
        passive = frozenset(self.actuation.passive)
        self.coordinates = coordinates(self.q_joints, _couplings(spec, self.mujoco, self.q_joints),
                                       prefer_dependent=passive, file=spec.path.name)
        lower = model.lowerPositionLimit[self.q_idx].copy()
        upper = model.upperPositionLimit[self.q_idx].copy()
        self.q_lower, self.q_upper = lower, upper
        self.lower: np.ndarray
        self.upper: np.ndarray
        self.lower, self.upper = ((lower, upper) if self.coordinates.identity
                                  else self.coordinates.bounds(lower, upper))
        self.finger_slices = _finger_slices(spec, self.coordinates)
        self.pad_frames = [_pad_frame(model, spec, fi) for fi in range(len(spec.fingers))]
        self.data = model.createData()
        self.w_tau = (self.actuation.w_tau if self.actuation.direct
                      else self.actuation.u_max.copy())
        self.transmission: np.ndarray | None = (
            None if self.coordinates.identity and self.actuation.direct
            else self.actuation.B(self.coordinates.S))
        rates = [f.torque_rate_limits for f in spec.fingers]
        rated = [r for r in rates if r is not None]
        # joint torque-rate limits after the gear [N·m/s], spec order, or None
        self.tau_rate_limits: np.ndarray | None = (
            np.concatenate(rated).astype(float) if len(rated) == len(rates)
            and self.direct else None)
        if spec.planar:
            self._check_planar()
        self._check_mass_matrix()

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_mjcf(cls, path: str | Path, fingers: list[dict], object: dict,  # noqa: A002
                  root_body: str | None = None, planar: bool = False, **fields) -> Hand:
        """A hand from an MJCF file without a TOML spec (e.g. in a notebook).

        ``fingers``: one dict per finger with the keys of a spec's ``[[fingers]]`` table
        (``name``, ``joints``, ``pad_site`` / ``pad_geom`` or ``distal_link`` +
        ``pad_center`` + ``pad_radius``, ``contact_direction``, ...); ``object``: the keys of
        its ``[object]`` table; ``fields``: any other top-level spec field
        (``locked_joints``, ``couplings`` (list of dicts), ``shared_joints``,
        ``default_object_position``, ...).  Validated exactly as a spec file is.
        """
        path = Path(path)
        table = dict(fields, mjcf=str(path.resolve()), planar=planar, fingers=list(fingers),
                     object=dict(object))
        if root_body is not None:
            table["root_body"] = root_body
        table.setdefault("name", path.stem)
        return cls(spec_from_table(table, path.with_suffix(".toml")))

    @classmethod
    def from_pinocchio(cls, model: pin.Model, fingers: list[dict], object: dict,  # noqa: A002
                       planar: bool = False, name: str = "pinocchio-hand", **fields) -> Hand:
        """A hand from a pinocchio model built elsewhere (inertias, joint limits, frames;
        ``model.armature`` is kept where a finger gives no rotor_inertia).  ``fingers`` and
        ``object`` as for :meth:`from_mjcf` (each finger needs ``torque_limits``)."""
        if not isinstance(model, pin.Model):
            raise InvalidInputError(f"model must be a pinocchio.Model, got {show(model)}")
        table = dict(fields, urdf=name, planar=planar, fingers=list(fingers),
                     object=dict(object), name=name)
        return cls(spec_from_table(table, Path(f"{name}.toml"), given_model=name), model)

    # ------------------------------------------------------------------ display
    def __repr__(self) -> str:
        kind = "planar" if self.spec.planar else "spatial"
        extra = []
        if not self.coordinates.identity:
            extra.append(f"{len(self.coordinates.couplings)} coupled")
        if self.shared:
            extra.append(f"{len(self.shared)} shared")
        joints = f"{len(self.q_joints)} free joints" + (f" ({', '.join(extra)})" if extra
                                                         else "")
        if self.locked:
            joints += f", {len(self.locked)} locked"
        obj = self.spec.object
        return (f"Hand({self.name!r}: {kind}, {self.n_fingers} fingers, {joints}, "
                f"{self.n_joints} coordinates, {self.n_inputs} inputs; {obj.shape} object "
                f"{obj.mass:g} kg, μ = {obj.mu:g})")

    def _repr_html_(self) -> str:
        """A table for Jupyter: the fingers, the drive and the object."""
        from html import escape

        rows = []
        for fi, f in enumerate(self.spec.fingers):
            sl = self.finger_slices[fi]
            rows.append(f"<tr><td>{escape(f.name)}</td><td>{escape(', '.join(f.joints))}</td>"
                        f"<td>{sl.stop - sl.start}</td><td>{escape(str(f.contact))}</td>"
                        f"<td>{escape(f.distal_link)}</td><td>{f.pad_radius * 1000:.3g}</td></tr>")
        a = self.actuation
        drive = ("one actuator per joint" if self.direct else
                 f"{a.n_u} actuators for {self.n_joints} coordinates" +
                 (f"; passive: {', '.join(a.passive)}" if a.passive else ""))
        notes = [f"locked: {', '.join(self.locked)}"] if self.locked else []
        notes += [f"dependent (coupled): {', '.join(self.coordinates.dependent)}"] \
            if not self.coordinates.identity else []
        notes += [f"shared: {', '.join(self.shared)}"] if self.shared else []
        obj = self.spec.object
        return (f"<b>{escape(self.name)}</b> — {escape(self.spec.description)}<br>"
                "<table><tr><th>finger</th><th>joints</th><th>coordinates</th>"
                "<th>contact</th><th>distal link</th><th>pad radius [mm]</th></tr>"
                + "".join(rows) + "</table>"
                f"drive: {escape(drive)}<br>object: {escape(obj.shape)} "
                f"{escape(str(list(obj.size)))} m, {obj.mass:g} kg, μ = {obj.mu:g}"
                + "".join(f"<br>{escape(n)}" for n in notes))

    # ------------------------------------------------------------------ structure
    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def n_fingers(self) -> int:
        return len(self.spec.fingers)

    @property
    def n_joints(self) -> int:
        """Number of independent coordinates θ (the columns of J_CF; = joints without
        couplings)."""
        return self.coordinates.n_theta

    @property
    def n_inputs(self) -> int:
        """Number of normalized inputs û (actuators; = joints for direct hands)."""
        return self.actuation.n_u

    @property
    def theta_names(self) -> tuple[str, ...]:
        """Names of θ: the independent joints, finger by finger, shared last."""
        return self.coordinates.independent

    @property
    def direct(self) -> bool:
        """One actuator per joint, no coupling, no shared joint, no spring: the paper's
        hand (every capability of dmgrasp applies)."""
        return (self.transmission is None and not self.shared
                and not self.actuation.has_springs)

    def require_direct(self, what: str) -> None:
        """Raise InvalidInputError when ``what`` (e.g. "pose gradients") needs a
        :attr:`direct` hand."""
        if self.direct:
            return
        why = [w for w, on in (("couplings", not self.coordinates.identity),
                               ("shared joints", bool(self.shared)),
                               ("a transmission", not self.actuation.direct),
                               ("joint springs", self.actuation.has_springs)) if on]
        raise InvalidInputError(
            f"{what} are computed for hands whose joints are each directly actuated and "
            f"belong to one finger; hand {self.name!r} has {', '.join(why)}; use solve, "
            "compare, map, capability or view for it")

    @property
    def contact_models(self) -> tuple[ContactModel, ...]:
        """Every finger's contact model (point, soft-linear or soft-elliptic)."""
        return tuple(f.contact for f in self.spec.fingers)

    @property
    def soft(self) -> bool:
        """True when some finger has a soft-finger contact."""
        return any(c.soft for c in self.contact_models)

    def finger_columns(self, finger: int) -> np.ndarray:
        """Indices of the coordinates θ that move finger ``finger``: its own and the
        shared ones."""
        own = np.arange(self.finger_slices[finger].start, self.finger_slices[finger].stop)
        shared = np.arange(self.finger_slices[-1].stop, self.n_joints) if self.shared else \
            np.zeros(0, dtype=int)
        return np.concatenate([own, shared]).astype(int)

    def finger_seed(self, finger: int) -> np.ndarray | None:
        """The spec's ``seed`` of a finger (one angle per joint [rad]) in θ: the angles of
        its independent joints."""
        f = self.spec.fingers[finger]
        if f.seed is None:
            return None
        own = dict(zip(f.joints, f.seed, strict=True))
        sl = self.finger_slices[finger]
        return np.array([own[j] for j in self.theta_names[sl]])

    def joint_angles(self, theta: np.ndarray) -> dict[str, float]:
        """Every joint of the model at coordinates θ [rad]: the free joints (q = q₀ + S θ,
        dependent ones included) and the locked ones."""
        q = self.coordinates.q(np.asarray(theta, dtype=float))
        out = {j: float(v) for j, v in zip(self.q_joints, q, strict=True)}
        out.update(self.locked)
        return out

    def q_model(self, q: np.ndarray) -> np.ndarray:
        """Coordinates θ → pinocchio configuration vector (a new array)."""
        qm = self._kinematics.neutral.copy()
        qm[self.q_idx] = self.coordinates.q(q)
        return qm

    @cached_property
    def _kinematics(self) -> _Kinematics:
        """What the evaluation methods below reuse at every call (fixed by the model)."""
        return _Kinematics(pin.neutral(self.model), np.tril_indices(self.model.nv, -1),
                           self.actuation.has_springs)

    def _check_mass_matrix(self) -> None:
        """M_θ (with armature) must be positive definite: every coordinate moves some
        inertia.  Checked at q = 0 when the hand is loaded, so that a massless chain is
        reported as a model error rather than as a singular grasp at every pose."""
        M = self.mass_matrix(np.zeros(self.n_joints))
        groups = ([(f.name, self.finger_slices[fi]) for fi, f in enumerate(self.spec.fingers)]
                  if not self.shared else [("hand", slice(0, self.n_joints))])
        for name, sl in groups:
            ev = np.linalg.eigvalsh(M[sl, sl])
            if not np.all(np.isfinite(ev)) or ev[0] <= RCOND_MODEL * max(ev[-1], 0.0):
                raise ModelFileError(
                    f"{self.spec.path.name}: finger {name!r}: its joint-space inertia M_F is "
                    f"singular at q = 0 (eigenvalues {', '.join(f'{e:.3g}' for e in ev)} "
                    "kg·m²): a joint moves no inertia; give its links a mass and inertia in "
                    f"{self.spec.urdf.name} or the joint a rotor_inertia")

    def _check_planar(self) -> None:
        q0 = np.zeros(self.n_joints)
        for fi, f in enumerate(self.spec.fingers):
            jac = self.pad_jacobians(q0)[fi]
            cols = jac[:, self.finger_slices[fi]]
            if np.abs(cols[2, :]).max() > 1e-9 or np.abs(cols[3:5, :]).max() > 1e-9:
                raise ModelFileError(
                    f"{self.spec.path.name}: finger {f.name!r} is not planar: every joint axis "
                    "must be parallel to z and the pad must move in the x-y plane"
                )

    @cached_property
    def planar_chains(self) -> list[PlanarChain]:
        """Two-link geometry of every finger, read off the model at q = 0 (planar hands)."""
        q0 = np.zeros(self.n_joints)
        qm = self.q_model(q0)
        pin.forwardKinematics(self.model, self.data, qm)
        pin.updateFramePlacements(self.model, self.data)
        jac = self.pad_jacobians(q0)
        chains = []
        for fi, f in enumerate(self.spec.fingers):
            j1, j2 = (self.model.getJointId(j) for j in f.joints)
            p1 = self.data.oMi[j1].translation[:2]
            p2 = self.data.oMi[j2].translation[:2]
            pp = self.data.oMf[self.pad_frames[fi]].translation[:2]
            sl = self.finger_slices[fi]
            axes = jac[fi][5, sl]
            if not np.allclose(np.abs(axes), 1.0, atol=1e-9) or axes[0] != axes[1]:
                raise ModelFileError(
                    f"{self.spec.path.name}: finger {f.name!r}: both joint axes must be +z "
                    "or both -z"
                )
            l1, l2 = float(np.linalg.norm(p2 - p1)), float(np.linalg.norm(pp - p2))
            if l1 < 1e-9 or l2 < 1e-9:
                raise ModelFileError(
                    f"{self.spec.path.name}: finger {f.name!r} has a zero-length link")
            a1 = math.atan2(*(p2 - p1)[::-1])
            a2 = math.atan2(*(pp - p2)[::-1]) - a1
            chains.append(PlanarChain(p1.copy(), (l1, l2), (a1, a2), float(np.sign(axes[0]))))
        return chains

    # ------------------------------------------------------------------ dynamics
    def pad_placements(self, q: np.ndarray) -> list[pin.SE3]:
        """World placements of the pad centres at coordinates θ [rad]."""
        pin.forwardKinematics(self.model, self.data, self.q_model(q))
        pin.updateFramePlacements(self.model, self.data)
        return [self.data.oMf[f].copy() for f in self.pad_frames]

    def pad_jacobians(self, q: np.ndarray) -> list[np.ndarray]:
        """6 × n_θ frame Jacobians (LOCAL_WORLD_ALIGNED, [v; ω]) of the pad centres.

        Columns in θ order.  Units: m/rad (linear rows), 1 (angular rows).
        """
        return self.pad_kinematics(q)[1]

    def pad_kinematics(self, q: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """Pad-centre positions (n, 3) [m] and their Jacobians in θ, from one kinematics
        pass (J_q S with couplings)."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, self.q_model(q))  # and forward kinematics
        out, pos = [], []
        for f in self.pad_frames:
            # getFrameJacobian places the frame first: data.oMf[f] = oMi[parent] · placement
            out.append(self._theta_columns(pin.getFrameJacobian(model, data, f,
                                                                pin.LOCAL_WORLD_ALIGNED)))
            pos.append(data.oMf[f].translation)
        return np.array(pos), out

    def finger_pad(self, finger: int, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pad centre (3,) [m] of finger ``finger`` and the linear rows of its frame
        Jacobian in that finger's own coordinates θ_i (3 × n_θi) [m/rad], at coordinates θ
        = q: the numbers of :meth:`pad_kinematics` for that finger, bit for bit, without
        the other pads (the inverse kinematics' step)."""
        model, data, f = self.model, self.data, self.pad_frames[finger]
        pin.computeJointJacobians(model, data, self.q_model(q))
        jac = self._theta_columns(pin.getFrameJacobian(model, data, f, pin.LOCAL_WORLD_ALIGNED))
        placement = pin.updateFramePlacement(model, data, f)  # a copy: oMi[parent] · placement
        return placement.translation.copy(), jac[:3, self.finger_slices[finger]]

    def _theta_columns(self, jac: np.ndarray) -> np.ndarray:
        """A 6 × n_v frame Jacobian of the model → its columns in θ (J_q S)."""
        jac = jac if self._identity_order else jac[:, self.v_idx]
        return jac if self.coordinates.identity else jac @ self.coordinates.S

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M_F(θ) of (11) incl. armature [kg·m²] in θ (Sᵀ M_F S with couplings)."""
        M = pin.crba(self.model, self.data, self.q_model(q)).copy()
        lower = self._kinematics.lower
        M[lower] = M.T[lower]  # pinocchio guarantees the upper triangle only
        M = M if self._identity_order else M[np.ix_(self.v_idx, self.v_idx)]
        if self.coordinates.identity:
            return M
        S = self.coordinates.S
        return S.T @ M @ S

    def gravity_torque(self, q: np.ndarray, a_g: np.ndarray) -> np.ndarray:
        """g_F(θ) of (11) [N·m] for the gravity acceleration vector a_g [m/s²] (world), in
        θ; joint springs enter as g + k (q − q_ref) (a spring torque −k (q − q_ref) moves
        to the left-hand side like gravity)."""
        self.model.gravity.linear = np.asarray(a_g, dtype=float)
        g = pin.computeGeneralizedGravity(self.model, self.data, self.q_model(q))
        g = g[self.v_idx]  # a copy (fancy indexing)
        if self._kinematics.springs:
            g = g - self.actuation.spring_torque(self.coordinates.q(q))
        return g if self.coordinates.identity else self.coordinates.S.T @ g


# ---------------------------------------------------------------------- building a hand
def _load_model(spec: HandSpec, given: pin.Model | None, compiled=None):
    """The pinocchio model of every joint of the hand's model source, and MuJoCo's compiled
    model of an MJCF hand (None otherwise); ``compiled``: an MJCF hand's model compiled
    already (a simulation's ``mujoco.MjModel``)."""
    if given is not None:
        model = given.copy()
        check_inertias(model, spec.urdf.name)
        return model, None
    if spec.mjcf is not None:
        mj = mjcf_io.compile_mjcf(spec.mjcf) if compiled is None else compiled
        base = pin.SE3(rpy_matrix(spec.base_rpy), np.asarray(spec.base_xyz, dtype=float))
        tree = mjcf_io.build_model(mj, spec.root_body, spec.mjcf.name, base,
                                   spec.exclude_bodies)
        return tree.model, (mj, tree)
    parts = spec.parts or (URDFPart(spec.urdf, "", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),)
    for part in parts:
        check_urdf_inertials(part.path)
    try:
        if spec.parts or any(spec.base_xyz) or any(spec.base_rpy):
            xml = compose_urdf(parts, spec.base_xyz, spec.base_rpy, spec.name)
            return pin.buildModelFromXML(xml), None
        return pin.buildModelFromUrdf(str(spec.urdf)), None
    except Exception as exc:  # pinocchio/ElementTree raise various errors on bad XML
        raise ModelFileError(f"{spec.urdf.name}: could not load the URDF ({exc})") from None


def _with_mjcf_pads(spec: HandSpec, compiled) -> HandSpec:
    """Fingers with ``pad_site`` / ``pad_geom`` get their distal link, pad centre and
    radius from the compiled model."""
    mj, _ = compiled
    fingers = []
    for fi, f in enumerate(spec.fingers):
        where = f"fingers[{fi}]"
        if f.pad_site is not None:
            body, centre = mjcf_io.site_pad(mj, f.pad_site, spec.path.name, where)
            radius = f.pad_radius
        elif f.pad_geom is not None:
            body, centre, radius = mjcf_io.geom_pad(mj, f.pad_geom, spec.path.name, where)
        else:
            fingers.append(f)
            continue
        if f.distal_link and f.distal_link != body:
            raise ModelFileError(f"{spec.path.name}: {where}.distal_link {f.distal_link!r} "
                                 f"is not the body of its pad ({body!r}); remove distal_link")
        fingers.append(dataclasses.replace(f, distal_link=body, pad_center=centre,
                                           pad_radius=radius))
    return dataclasses.replace(spec, fingers=tuple(fingers))


def _joint_id(model: pin.Model, spec: HandSpec, joint: str) -> int:
    names = list(model.names)
    if joint not in names:
        kind = "MJCF" if spec.mjcf is not None else "URDF"
        where = next((f"fingers[{i}].joints" for i, f in enumerate(spec.fingers)
                      if joint in f.joints), "shared_joints")
        raise ModelFileError(
            f"{spec.path.name}: {where} names {joint!r}, which is not a movable joint of "
            f"the {kind} {spec.urdf.name}; known joints: {', '.join(names[1:])}")
    jid = model.getJointId(joint)
    if model.joints[jid].nq != 1 or model.joints[jid].nv != 1:
        raise ModelFileError(f"{spec.path.name}: joint {joint!r} must be a 1-DoF revolute "
                             "(or prismatic) joint")
    return jid


def _locked_angles(spec: HandSpec, model: pin.Model) -> dict[str, float]:
    """Every joint of the model that is neither a finger's nor shared, with its angle
    [rad]: the spec's ``locked_joints``, and 0 (clamped into the joint's limits) for a
    joint that moves no finger (e.g. the unused fingers of a hand).  A joint that moves a
    finger must be listed somewhere."""
    names = list(model.names)[1:]
    listed = set(j for f in spec.fingers for j in f.joints) | set(spec.shared_joints)
    locked = dict(spec.locked_joints)
    for j in locked:
        if j not in names:
            raise ModelFileError(f"{spec.path.name}: locked_joints names {j!r}, which is not "
                                 f"a joint of {spec.urdf.name}; joints: {', '.join(names)}")
    for fi, f in enumerate(spec.fingers):
        if f.distal_link and model.existBodyName(f.distal_link):
            jid = model.frames[model.getFrameId(f.distal_link, pin.BODY)].parentJoint
            for a in model.supports[jid][1:]:
                name = model.names[a]
                if name not in listed and name not in locked:
                    raise ModelFileError(
                        f"{spec.path.name}: joint {name!r} moves finger {f.name!r} but no "
                        f"field lists it; add it to fingers[{fi}].joints, shared_joints or "
                        "locked_joints (name = angle in degrees)")
    for jid in range(1, model.njoints):
        name = model.names[jid]
        if name in listed or name in locked or model.joints[jid].nq == 0:
            continue
        iq = model.joints[jid].idx_q
        lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
        locked[name] = float(np.clip(0.0, lo, hi))
    for name, v in locked.items():
        jid = model.getJointId(name)
        if model.joints[jid].nq != 1:
            raise ModelFileError(f"{spec.path.name}: locked joint {name!r} must be a 1-DoF "
                                 "joint")
        iq = model.joints[jid].idx_q
        lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
        if not lo - 1e-9 <= v <= hi + 1e-9:
            raise ModelFileError(
                f"{spec.path.name}: locked_joints.{name} = {math.degrees(v):g}° lies outside "
                f"the joint's limits [{math.degrees(lo):.2f}°, {math.degrees(hi):.2f}°]")
    return locked


def _lock(model: pin.Model, locked: dict[str, float]) -> pin.Model:
    """The model with the locked joints fixed at their angles (pinocchio's reduced model)."""
    if not locked:
        return model
    q_ref = pin.neutral(model)
    ids = []
    for name, v in locked.items():
        jid = model.getJointId(name)
        q_ref[model.joints[jid].idx_q] = v
        ids.append(jid)
    arm = model.armature.copy()
    keep = [model.joints[j].idx_v for j in range(1, model.njoints) if j not in ids
            and model.joints[j].nv == 1]
    reduced = pin.buildReducedModel(model, sorted(ids), q_ref)
    reduced.armature = arm[keep] if len(arm) == model.nv else np.zeros(reduced.nv)
    return reduced


def _finger_slices(spec: HandSpec, coords: Coordinates) -> list[slice]:
    """θ slice of every finger (its independent joints; θ keeps q's order)."""
    owner = {j: fi for fi, f in enumerate(spec.fingers) for j in f.joints}
    out = []
    k = 0
    for fi in range(len(spec.fingers)):
        n = sum(1 for j in coords.independent if owner.get(j) == fi)
        out.append(slice(k, k + n))
        k += n
    return out


def _pad_frame(model: pin.Model, spec: HandSpec, fi: int) -> int:
    """A frame at finger ``fi``'s pad centre on its distal link."""
    f = spec.fingers[fi]
    kind = "MJCF" if spec.mjcf is not None else "URDF"
    if not model.existBodyName(f.distal_link):
        raise ModelFileError(
            f"{spec.path.name}: fingers[{fi}].distal_link {f.distal_link!r} is not a "
            f"link of the {kind} {spec.urdf.name}")
    body = model.getFrameId(f.distal_link, pin.BODY)
    parent_joint = model.frames[body].parentJoint
    if parent_joint != model.getJointId(f.joints[-1]):
        raise ModelFileError(
            f"{spec.path.name}: fingers[{fi}].distal_link {f.distal_link!r} does not "
            f"move with the finger's last joint {f.joints[-1]!r}")
    placement = model.frames[body].placement * pin.SE3(
        np.eye(3), np.asarray(f.pad_center, dtype=float))
    return model.addFrame(pin.Frame(f"{f.name}_pad", parent_joint, body, placement,
                                    pin.OP_FRAME))


def _couplings(spec: HandSpec, compiled, joints: tuple[str, ...]) -> tuple[Coupling, ...]:
    """The MJCF's equality couplings among the free joints, then the spec's."""
    out: tuple[Coupling, ...] = ()
    if compiled is not None:
        mj, tree = compiled
        out = tuple(c for c in mjcf_io.couplings(mj, tree, _mjcf_name(spec))
                    if any(j in joints for j in c.joints))
        locked_only = [c for c in out if not all(j in joints for j in c.joints)]
        if locked_only:
            c = locked_only[0]
            raise ModelFileError(f"{spec.path.name}: {c.source} couples the locked joint(s) "
                                 f"{[j for j in c.joints if j not in joints]} with free ones; "
                                 "lock all of its joints or none")
    return out + spec.couplings


def check_inertias(model: pin.Model, file: str) -> None:
    """Every body's mass in {0} ∪ [10⁻⁹, 10⁶] kg and a positive semidefinite inertia with
    moments ≤ INERTIA_MAX (the checks :func:`check_urdf_inertials` makes on URDFs, here on
    a model given in Python)."""
    for j in range(1, model.njoints):
        Y = model.inertias[j]
        m = float(Y.mass)
        name = model.names[j]
        if not np.isfinite(m) or m < 0 or m > SI_MAX or 0 < m < 1e-9:
            raise ModelFileError(f"{file}: the body of joint {name!r} has mass {m:g} kg; give "
                                 "0 or a mass within [1e-09, 1e+06] kg")
        ev = np.linalg.eigvalsh(Y.inertia)
        if not np.all(np.isfinite(ev)) or ev[-1] > INERTIA_MAX or \
                ev[0] < -1e-9 * max(abs(ev[-1]), 1e-30):
            raise ModelFileError(f"{file}: the body of joint {name!r} has an inertia that is "
                                 f"not positive semidefinite or out of range (principal "
                                 f"moments {', '.join(f'{e:.3g}' for e in ev)} kg·m²)")


def _drive(spec: HandSpec, compiled, q_joints: tuple[str, ...], model: pin.Model,
           v_idx: np.ndarray) -> tuple[Actuation, HandSpec, np.ndarray]:
    """The hand's actuation over q, its spec with the drive fields of MJCF fingers filled
    in (gear_ratios, torque_limits, rotor_inertia of fingers driven joint by joint), and
    the armature over q [kg·m²].

    URDF (and given) models: one actuator per joint, the spec's torque limits (and
    ``shared_torque_limits``), armature rotor_inertia × gear² (a given model's armature
    where a finger has no rotor_inertia).  MJCF: the compiled model's actuators
    (:func:`planner.model.mjcf.actuators`); a finger's ``torque_limits`` in the spec replace
    the joint actuators of its joints, ``gear_ratios`` default to the actuators' gear and
    ``rotor_inertia`` replaces MuJoCo's armature by rotor_inertia × gear².
    """
    base = np.asarray(model.armature, dtype=float)[v_idx] if len(model.armature) == model.nv \
        else np.zeros(len(q_joints))
    if compiled is None:
        limits = np.concatenate([f.torque_limits for f in spec.fingers] +
                                [np.asarray(spec.shared_torque_limits, dtype=float)])
        if len(limits) != len(q_joints):
            raise ModelFileError(f"{spec.path.name}: shared_torque_limits must give one torque "
                                 f"limit per shared joint ({len(spec.shared_joints)}) [N·m]")
        arm = np.concatenate([f.armature if f.rotor_inertia else base[_sl(spec, fi)]
                              for fi, f in enumerate(spec.fingers)] +
                             [base[len(limits) - len(spec.shared_joints):]])
        act = joint_actuation(q_joints, limits)
    else:
        act, spec, arm = _mjcf_drive(spec, compiled, q_joints, base)
    return _without(act, spec), spec, arm


def _without(act: Actuation, spec: HandSpec) -> Actuation:
    """The actuation without the spec's ``disabled_actuators``."""
    if not spec.disabled_actuators:
        return act
    unknown = [n for n in spec.disabled_actuators if n not in act.names]
    if unknown:
        raise ModelFileError(f"{spec.path.name}: disabled_actuators names {unknown[0]!r}, "
                             f"which is not an actuator of the hand; actuators: "
                             f"{', '.join(act.names)}")
    keep = [c for c, name in enumerate(act.names) if name not in spec.disabled_actuators]
    return dataclasses.replace(act, names=tuple(act.names[c] for c in keep), A=act.A[:, keep],
                               u_max=act.u_max[keep])


def _mjcf_name(spec: HandSpec) -> str:
    """The model file named in messages about a compiled MJCF (the spec's own name when the
    model was compiled elsewhere)."""
    return spec.mjcf.name if spec.mjcf is not None else spec.path.name


def _sl(spec: HandSpec, fi: int) -> slice:
    k = sum(len(f.joints) for f in spec.fingers[:fi])
    return slice(k, k + len(spec.fingers[fi].joints))


def _mjcf_drive(spec: HandSpec, compiled, q_joints: tuple[str, ...], base: np.ndarray
                ) -> tuple[Actuation, HandSpec, np.ndarray]:
    mj, tree = compiled
    file = spec.path.name
    given = {j: float(t) for f in spec.fingers if f.torque_limits
             for j, t in zip(f.joints, f.torque_limits, strict=True)}
    given.update(zip(spec.shared_joints, spec.shared_torque_limits, strict=False))
    owner = {j: fi for fi, f in enumerate(spec.fingers) for j in f.joints}
    cols: list[tuple[str, np.ndarray, float]] = []
    gears: dict[str, float] = {}
    for a in mjcf_io.actuators(mj, tree.joints, _mjcf_name(spec)):
        col = np.array([a.moment.get(j, 0.0) for j in q_joints])
        mine = [j for j in a.moment if j in given]
        if mine:
            if a.kind == "joint":
                gears[mine[0]] = abs(a.gear)
                continue
            raise ModelFileError(f"{file}: torque_limits given for joint {mine[0]!r} replace "
                                 f"its MJCF actuators, but tendon actuator {a.name!r} drives "
                                 "it too; remove the spec's torque_limits of that finger")
        if not col.any():
            continue  # it moves locked joints only
        if a.kind == "joint":
            gears[next(iter(a.moment))] = abs(a.gear)
        if a.force_limit is None:
            j = next(iter(a.moment))
            if a.kind == "joint" and j in owner:
                raise ModelFileError(
                    f"{file}: fingers[{owner[j]}].torque_limits is required: the MJCF gives "
                    f"no actuator force range for joint {j!r} (give forcerange or a motor "
                    "ctrlrange, or torque_limits in the spec, N·m)")
            raise ModelFileError(f"{file}: actuator {a.name!r} gives no force range; give its "
                                 "forcerange in the MJCF (or torque limits in the spec)")
        cols.append((a.name, col, a.force_limit))
    for j, t in given.items():
        col = np.array([1.0 if q == j else 0.0 for q in q_joints])
        cols.append((j, col, t))
    cols.sort(key=lambda c: int(np.flatnonzero(c[1])[0]))
    for name, col, u in cols:
        t = float(np.abs(col).max() * u)
        if not 1e-9 <= t <= 1e6:
            j = q_joints[int(np.argmax(np.abs(col)))]
            where = (f"fingers[{owner[j]}].torque_limits" if j in owner else
                     "the actuator's forcerange")
            raise ModelFileError(f"{file}: joint {j!r}: torque limit {t:g} N·m (from the MJCF "
                                 f"actuator {name!r}) must lie in [1e-09, 1e+06]; give {where}")
    k, ref = mjcf_io.springs(mj, tree)
    tree_index = [tree.joints.index(j) for j in q_joints]
    act = Actuation(names=tuple(c[0] for c in cols), joints=q_joints,
                    A=np.column_stack([c[1] for c in cols]) if cols else
                    np.zeros((len(q_joints), 0)),
                    u_max=np.array([c[2] for c in cols], dtype=float),
                    stiffness=k[tree_index], q_ref=ref[tree_index])
    return _filled_mjcf_fingers(spec, act, gears, base)


def _filled_mjcf_fingers(spec: HandSpec, act: Actuation, gears: dict[str, float],
                         base: np.ndarray) -> tuple[Actuation, HandSpec, np.ndarray]:
    """MJCF fingers driven joint by joint get gear_ratios, torque_limits and rotor_inertia
    filled in (the spec's where given); the armature over q."""
    fingers, arm = [], base.copy()
    q_joints = act.joints
    for fi, f in enumerate(spec.fingers):
        sl = _sl(spec, fi)
        gear = f.gear_ratios or tuple(gears.get(j, 1.0) for j in f.joints)
        g = np.asarray(gear, dtype=float)
        if f.rotor_inertia:
            arm[sl] = np.asarray(f.rotor_inertia) * g**2
        rotor = f.rotor_inertia or tuple(float(x) for x in base[sl] / g**2)
        limits = f.torque_limits
        if not limits:
            taus: list[float] = []  # while every joint has an actuator of its own
            for j in f.joints:
                col = [c for c in range(act.n_u) if act.A[q_joints.index(j), c] != 0]
                if not (len(col) == 1 and np.count_nonzero(act.A[:, col[0]]) == 1):
                    break
                taus.append(float(abs(act.A[q_joints.index(j), col[0]]) * act.u_max[col[0]]))
            limits = tuple(taus) if len(taus) == len(f.joints) else ()
        fingers.append(dataclasses.replace(f, gear_ratios=tuple(float(x) for x in g),
                                           torque_limits=limits, rotor_inertia=rotor))
    return act, dataclasses.replace(spec, fingers=tuple(fingers)), arm


def load_hand(hand: str | Path, object: str | None = None,  # noqa: A002
              contact=None) -> Hand:
    """Load a hand from a bundled model name (e.g. ``"paper-2f"``) or a spec file path;
    ``object`` selects one of the spec's alternative objects (``[objects.NAME]``);
    ``contact`` ("point", "soft-linear:GAMMA", "soft-elliptic:GAMMA" with GAMMA in m, or a
    :class:`~planner.model.contacts.ContactModel`) replaces every finger's contact model."""
    return Hand(load_spec(resolve_hand_path(hand), contact).with_object(object))
