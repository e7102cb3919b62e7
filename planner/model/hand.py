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
from planner.model.contacts import ContactModel
from planner.model.spec import HandSpec, URDFPart, load_spec
from planner.model.urdf import compose_urdf
from planner.options import INERTIA_MAX, parse_number, parse_si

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
    """Validate every ``<inertial>`` of a URDF before pinocchio reads it.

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
class PlanarChain:
    """Geometry of a planar two-link finger extracted from the URDF at q = 0.

    Angles: link k's absolute angle is ``phi[k] + sign * (q_1 + ... + q_k)``.
    """

    base: np.ndarray  # first joint position, (2,) [m]
    lengths: tuple[float, float]  # [m]
    phi: tuple[float, float]  # zero-configuration angle offsets [rad]
    sign: float  # +1 if the joint axes are +z, -1 if -z


class Hand:
    """A multifingered hand loaded from a spec (see :func:`load_hand`)."""

    def __init__(self, spec: HandSpec):
        self.spec = spec
        if spec.mjcf is not None:
            self.model = mjcf_io.build_model(spec.mjcf)
            if any(spec.base_xyz) or any(spec.base_rpy):
                mjcf_io.place_base(self.model, spec.base_xyz, spec.base_rpy)
        else:
            for part in spec.parts or (URDFPart(spec.urdf, "", (0.0, 0.0, 0.0),
                                                (0.0, 0.0, 0.0)),):
                check_urdf_inertials(part.path)
            try:
                if spec.parts or any(spec.base_xyz) or any(spec.base_rpy):
                    parts = spec.parts or (URDFPart(spec.urdf, "", (0.0, 0.0, 0.0),
                                                    (0.0, 0.0, 0.0)),)
                    xml = compose_urdf(parts, spec.base_xyz, spec.base_rpy, spec.name)
                    self.model = pin.buildModelFromXML(xml)
                else:
                    self.model = pin.buildModelFromUrdf(str(spec.urdf))
            except Exception as exc:  # pinocchio/ElementTree raise various errors on bad XML
                raise ModelFileError(
                    f"{spec.urdf.name}: could not load the URDF ({exc})") from None
        model = self.model
        names = list(model.names)
        self.joint_ids: list[int] = []
        for fi, f in enumerate(spec.fingers):
            for j in f.joints:
                if j not in names:
                    raise ModelFileError(
                        f"{spec.path.name}: fingers[{fi}].joints names {j!r}, which is not a "
                        f"movable joint of {spec.urdf.name}; known joints: {', '.join(names[1:])}"
                    )
                jid = model.getJointId(j)
                if model.joints[jid].nq != 1 or model.joints[jid].nv != 1:
                    raise ModelFileError(
                        f"{spec.path.name}: joint {j!r} must be a 1-DoF revolute joint"
                    )
                self.joint_ids.append(jid)
        if model.nv != len(self.joint_ids):
            extra = [n for i, n in enumerate(names) if i > 0 and i not in self.joint_ids]
            kind = "MJCF" if spec.mjcf is not None else "URDF"
            raise ModelFileError(
                f"{spec.path.name}: the {kind} has joints no finger lists ({', '.join(extra)}); "
                f"add them to a finger or make them fixed in the {kind}"
            )
        self.v_idx = np.array([model.joints[j].idx_v for j in self.joint_ids])
        self._identity_order = bool(np.array_equal(self.v_idx, np.arange(model.nv)))
        self.q_idx = np.array([model.joints[j].idx_q for j in self.joint_ids])
        self.lower = model.lowerPositionLimit[self.q_idx].copy()
        self.upper = model.upperPositionLimit[self.q_idx].copy()
        arm = np.zeros(model.nv)
        if spec.mjcf is not None:
            spec, arm_spec = _with_mjcf_actuation(spec, model, self.v_idx)
            arm[self.v_idx] = arm_spec
            self.spec = spec
        else:
            arm[self.v_idx] = np.concatenate([f.armature for f in spec.fingers])
        model.armature = arm
        self.pad_frames: list[int] = []
        for fi, f in enumerate(spec.fingers):
            if not model.existBodyName(f.distal_link):
                raise ModelFileError(
                    f"{spec.path.name}: fingers[{fi}].distal_link {f.distal_link!r} is not a "
                    f"link of {spec.urdf.name}"
                )
            body = model.getFrameId(f.distal_link, pin.BODY)
            parent_joint = model.frames[body].parentJoint
            if parent_joint != model.getJointId(f.joints[-1]):
                raise ModelFileError(
                    f"{spec.path.name}: fingers[{fi}].distal_link {f.distal_link!r} does not "
                    f"move with the finger's last joint {f.joints[-1]!r}"
                )
            placement = model.frames[body].placement * pin.SE3(
                np.eye(3), np.asarray(f.pad_center, dtype=float)
            )
            frame = pin.Frame(f"{f.name}_pad", parent_joint, body, placement, pin.OP_FRAME)
            self.pad_frames.append(model.addFrame(frame))
        self.data = model.createData()
        # tau limits in spec order: W_tau diagonal [N m]
        self.w_tau = np.concatenate([f.torque_limits for f in spec.fingers])
        rates = [f.torque_rate_limits for f in spec.fingers]
        # joint torque-rate limits after the gear [N·m/s], spec order, or None
        self.tau_rate_limits: np.ndarray | None = (
            np.concatenate(rates).astype(float) if all(r is not None for r in rates) else None)
        self.finger_slices: list[slice] = []
        k = 0
        for f in spec.fingers:
            self.finger_slices.append(slice(k, k + len(f.joints)))
            k += len(f.joints)
        if spec.planar:
            self._check_planar()
        self._check_mass_matrix()

    # ------------------------------------------------------------------ structure
    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def n_fingers(self) -> int:
        return len(self.spec.fingers)

    @property
    def n_joints(self) -> int:
        return len(self.joint_ids)

    @property
    def contact_models(self) -> tuple[ContactModel, ...]:
        """Every finger's contact model (point, soft-linear or soft-elliptic)."""
        return tuple(f.contact for f in self.spec.fingers)

    @property
    def soft(self) -> bool:
        """True when some finger has a soft-finger contact."""
        return any(c.soft for c in self.contact_models)

    def q_model(self, q: np.ndarray) -> np.ndarray:
        """Spec-ordered joint angles → pinocchio configuration vector."""
        qm = pin.neutral(self.model)
        qm[self.q_idx] = q
        return qm

    def _check_mass_matrix(self) -> None:
        """M_F (with armature) must be positive definite: every joint moves some inertia.
        Checked at q = 0 when the hand is loaded, so that a massless chain is reported as a
        model error rather than as a singular grasp at every pose."""
        M = self.mass_matrix(np.zeros(self.n_joints))
        for fi, f in enumerate(self.spec.fingers):
            sl = self.finger_slices[fi]
            ev = np.linalg.eigvalsh(M[sl, sl])
            if not np.all(np.isfinite(ev)) or ev[0] <= RCOND_MODEL * max(ev[-1], 0.0):
                raise ModelFileError(
                    f"{self.spec.path.name}: finger {f.name!r}: its joint-space inertia M_F is "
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
        """World placements of the pad centres at spec-ordered joint angles q [rad]."""
        pin.forwardKinematics(self.model, self.data, self.q_model(q))
        pin.updateFramePlacements(self.model, self.data)
        return [self.data.oMf[f].copy() for f in self.pad_frames]

    def pad_jacobians(self, q: np.ndarray) -> list[np.ndarray]:
        """6 × n_q frame Jacobians (LOCAL_WORLD_ALIGNED, [v; ω]) of the pad centres.

        Columns in spec joint order.  Units: m/rad (linear rows), 1 (angular rows).
        """
        return self.pad_kinematics(q)[1]

    def pad_kinematics(self, q: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """Pad-centre positions (n, 3) [m] and their Jacobians, from one kinematics pass."""
        qm = self.q_model(q)
        pin.computeJointJacobians(self.model, self.data, qm)  # includes forward kinematics
        pin.updateFramePlacements(self.model, self.data)
        pos = np.array([self.data.oMf[f].translation for f in self.pad_frames])
        out = []
        for f in self.pad_frames:
            jac = pin.getFrameJacobian(self.model, self.data, f, pin.LOCAL_WORLD_ALIGNED)
            out.append(jac if self._identity_order else jac[:, self.v_idx])
        return pos, out

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M_F(θ) of (11) incl. armature [kg·m²], spec order (block diagonal per finger)."""
        M = pin.crba(self.model, self.data, self.q_model(q))
        M = np.triu(M) + np.triu(M, 1).T  # pinocchio guarantees the upper triangle only
        return M if self._identity_order else M[np.ix_(self.v_idx, self.v_idx)]

    def gravity_torque(self, q: np.ndarray, a_g: np.ndarray) -> np.ndarray:
        """g_F(θ) of (11) [N·m] for the gravity acceleration vector a_g [m/s²] (world)."""
        self.model.gravity.linear = np.asarray(a_g, dtype=float)
        g = pin.computeGeneralizedGravity(self.model, self.data, self.q_model(q))
        return g[self.v_idx].copy()


def load_hand(hand: str | Path, object: str | None = None,  # noqa: A002
              contact=None) -> Hand:
    """Load a hand from a bundled model name (e.g. ``"paper-2f"``) or a spec file path;
    ``object`` selects one of the spec's alternative objects (``[objects.NAME]``);
    ``contact`` ("point", "soft-linear:GAMMA", "soft-elliptic:GAMMA" with GAMMA in m, or a
    :class:`~planner.model.contacts.ContactModel`) replaces every finger's contact model."""
    return Hand(load_spec(resolve_hand_path(hand), contact).with_object(object))


def _with_mjcf_actuation(spec: HandSpec, model: pin.Model, v_idx: np.ndarray
                         ) -> tuple[HandSpec, np.ndarray]:
    """An MJCF hand's spec with the gear ratios, rotor inertias and torque limits it left
    out taken from the MJCF (:mod:`planner.model.mjcf`), and the armature (spec order):
    the MJCF's, or rotor_inertia × gear² where the spec gives rotor_inertia."""
    acts = mjcf_io.actuators(spec.mjcf)
    fingers, arm = [], []
    k = 0
    for fi, f in enumerate(spec.fingers):
        nj = len(f.joints)
        a_mjcf = np.asarray(model.armature[v_idx[k:k + nj]], dtype=float)
        k += nj
        gear = f.gear_ratios or tuple(acts[j].gear if j in acts else 1.0 for j in f.joints)
        g = np.asarray(gear, dtype=float)
        if f.torque_limits:
            limits = f.torque_limits
        else:
            missing = [j for j in f.joints if j not in acts or acts[j].torque_limit is None]
            if missing:
                raise ModelFileError(
                    f"{spec.path.name}: fingers[{fi}].torque_limits is required: the MJCF "
                    f"gives no actuator force range for joint {missing[0]!r} (give "
                    "forcerange or a motor ctrlrange, or torque_limits in the spec, N·m)")
            limits = tuple(float(acts[j].torque_limit) for j in f.joints)
            for j, t in zip(f.joints, limits, strict=True):
                if not 1e-9 <= t <= 1e6:
                    raise ModelFileError(
                        f"{spec.path.name}: joint {j!r}: torque limit {t:g} N·m (from the "
                        "MJCF actuator) must lie in [1e-09, 1e+06]; give "
                        f"fingers[{fi}].torque_limits")
        if f.rotor_inertia:
            rotor = tuple(f.rotor_inertia)
            arm.append(np.asarray(rotor) * g**2)
        else:
            rotor = tuple(float(x) for x in a_mjcf / g**2)
            arm.append(a_mjcf)
        fingers.append(dataclasses.replace(f, gear_ratios=tuple(float(x) for x in g),
                                           torque_limits=tuple(float(x) for x in limits),
                                           rotor_inertia=rotor))
    return dataclasses.replace(spec, fingers=tuple(fingers)), np.concatenate(arm)
