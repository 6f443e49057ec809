"""A hand as data: a two-finger prismatic gripper from a YAML description file and its model.

The description (:class:`HandDescription`, read with ``pydrake.common.yaml.yaml_load_typed``
through :func:`drake_grasp.typed_config.load_yaml`) names only what the model file cannot
say: which model, which body is the hand frame H, which joints are the fingers, which of
their collision geometries are pads, the closing family and, optionally, the grasp frame G.
Everything else is read from the model and checked against the description
(:func:`describe`): each finger joint's type, travel and effort (``read_sdf``), and, through
Drake's own parse of the model (so that any joint sign, any axis frame and ``relative_to``
poses mean what they mean in the scene), that the joint has an actuator (a URDF joint only
with a ``<transmission>``) and where each pad is in H at both ends of its joint's range. From
those:

* the closed end of a finger's range is ``q = 0`` (a range must end at 0) and its open end
  the other limit: ``[0, 0.055]`` opens with growing q (sign +1), ``[-0.055, 0]`` with
  shrinking q (sign -1); the travel is the smaller of the two fingers' ranges, the force
  limit the smaller effort (the squeeze is the same on both pads);
* each finger's opening direction in H is its pad's displacement over the range (so a joint
  axis given in a frame turned 180 degrees is read as what it does); the two must be
  opposite, the pads must face each other across the closing axis, and at q = 0 the pad
  faces must meet at the grasp centre (within :data:`FACE_TOLERANCE`), since the family's
  joint coordinate is the pad face's distance from the centre;
* G (the grasp frame, the same definition for every two-finger hand): origin midway between
  the pad centres, x the closing axis pointing to the first finger, z the approach (the
  description's ``approach_H``, else the direction from H's origin to G made orthogonal to
  x), y = z x x. A description may give ``X_HG`` itself: it is checked against the pads.

The hand is a :class:`DescribedHand`, a :class:`~drake_grasp.hands.parallel_jaw.
ParallelJawHand` whose frames come from G (docs/hands.md "A hand as a description file").
"""

# No ``from __future__ import annotations``: yaml_load_typed reads the field types, which must
# stay types (as in pipeline/config.py).
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.hands.parallel_jaw import ParallelJawHand
from drake_grasp.mechanics.contact import ContactModel

#: The closing families a description may name: ``prismatic`` read here, the others by
#: :mod:`drake_grasp.hands.families` (a new family needs Python: a Closing).
FAMILIES = ("prismatic", "linkage", "radial")
#: How far the pad faces may be from the grasp centre at q = 0, the pads from the closing
#: axis and X_HG's origin from the pads' midpoint [m].
FACE_TOLERANCE = 1e-3
#: Largest angle between directions that must agree (opening axes, X_HG's x) [deg].
ANGLE_TOLERANCE_DEG = 1.0
#: The stand-in's squeeze range as fractions of the force limit when a description gives
#: none: the Panda's 10-20 N of 70 N (hands/panda.py), so that it fits any gripper's limit.
STANDIN_SQUEEZE_FRACTIONS = (1.0 / 7.0, 2.0 / 7.0)
#: R_WG of the top-down grasp at yaw 0: approach down (G_z = -W_z), closing along W_y
#: (G_x = W_y, the first finger towards +W_y), G_y = G_z x G_x = W_x.
R_WG_TOP_DOWN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass
class FingerDescription:
    """One finger of a description file.

    Attributes:
        joint: the finger's prismatic joint in the model (any axis frame, any sign: its range
            must end at 0, the closed end; the other limit is the open end).
        body: the body whose collision geometries are the pads ("" = the joint's child).
        pads: a regular expression a pad geometry's collision name must match in full
            ("" = every collision geometry of ``body``).
        label: the prefix of the finger's log columns ("" = ``finger<i>``).
    """

    joint: str = ""
    body: str = ""
    pads: str = ""
    label: str = ""


@dataclass
class HandDescription:
    """A two-finger gripper described by a YAML file (module docstring; every field below may
    appear in the file, those without a default must).

    Attributes:
        name: the hand's name (log columns, messages; ``--hand`` takes the file's path).
        model: the model file: a ``package://`` URL, a ``file://`` URL, or a path relative to
            the description file's folder.
        base_body: the body the palm carriage drives; its frame is the hand frame H.
        family: the closing family: ``"prismatic"`` (two prismatic fingers closing on one
            axis, :mod:`drake_grasp.sim.prismatic_closing`); a ``linkage`` or ``radial`` file
            has its family's fields instead (:mod:`drake_grasp.hands.families`).
        fingers: the two fingers, the first the one G_x points to.
        approach_H: the approach direction in H (3 numbers, need not be unit; [] = from H's
            origin towards the pads' midpoint, orthogonal to the closing axis).
        X_HG: the grasp frame G in H as a 4 x 4 homogeneous matrix (four rows of four
            numbers; [] = derived from the pads and ``approach_H``). Checked against the
            pads: its origin at their midpoint, its x along the closing axis.
        contact_model: the force optimiser's model of one pad: ``"soft_finger"`` (a flat pad
            transmits a torsional moment) or ``"point_with_friction"``.
        standin_squeeze_range: the stand-in sampler's squeeze per finger [N] as [low, high]
            ([] = 1/7 .. 2/7 of the force limit).
        pose_conventions: other grasp conventions' gripper frames A: name -> X_HA (4 x 4, as
            :attr:`~drake_grasp.hands.base.Hand.pose_conventions`), e.g. ``acronym`` for
            grasp files in ACRONYM's convention (``label``).
    """

    name: str = ""
    model: str = ""
    base_body: str = ""
    family: str = "prismatic"
    fingers: list[FingerDescription] = field(default_factory=list)
    approach_H: list[float] = field(default_factory=list)
    X_HG: list[list[float]] = field(default_factory=list)
    contact_model: str = "soft_finger"
    standin_squeeze_range: list[float] = field(default_factory=list)
    pose_conventions: dict[str, list[list[float]]] = field(default_factory=dict)


@dataclass(frozen=True)
class DescribedHand(ParallelJawHand):
    """A two-finger prismatic hand built from a description file (module docstring).

    Attributes (besides :class:`~drake_grasp.hands.parallel_jaw.ParallelJawHand`'s):
        grasp_frame: X_HG, the grasp frame in H (four rows of four numbers).
        description_path: the description file it was read from ("" when built in Python).
        pad_face_offset: the mean pad face distance from G at q = 0 [m] (negative: past it).
        standin_squeeze: the stand-in sampler's squeeze per finger [N] (low, high).
        conventions: the description's ``pose_conventions`` as (name, X_HA rows) pairs.
        compliant_pads: every pad is compliant hydroelastic in the model (read from it).
    """

    grasp_frame: tuple[tuple[float, ...], ...] = tuple(tuple(r) for r in np.eye(4))
    description_path: str = ""
    pad_face_offset: float = 0.0
    standin_squeeze: tuple[float, float] = (10.0, 20.0)
    conventions: tuple = ()
    compliant_pads: bool = False

    def hydroelastic_pads(self) -> bool:
        """True when the model declares every pad compliant hydroelastic: the scene then makes
        the object rigid hydroelastic (pressure patches instead of point contact)."""
        return self.compliant_pads

    @property
    def pose_conventions(self) -> dict:
        """Other conventions' gripper frames: name -> X_HA (4 x 4), from the description."""
        return {name: np.array(X, dtype=float) for name, X in self.conventions}

    @property
    def X_HG(self) -> np.ndarray:
        """The grasp frame G in H (4 x 4): origin midway between the pads, z the approach,
        x the closing axis towards the first finger."""
        return np.array(self.grasp_frame, dtype=float)

    @property
    def standin_squeeze_range(self) -> tuple[float, float]:
        return self.standin_squeeze

    @property
    def p_PF(self) -> tuple[float, float, float]:
        """The grasp centre (G's origin) in H [m]."""
        return tuple(float(v) for v in self.X_HG[:3, 3])

    def approach_direction_H(self) -> np.ndarray:
        return self.X_HG[:3, 2].copy()

    def top_down_rotation(self) -> np.ndarray:
        """R_WH that puts G at :data:`R_WG_TOP_DOWN`: approach down, closing along W_y."""
        return R_WG_TOP_DOWN @ self.X_HG[:3, :3].T

    def hand_pose_for_targets(self, targets_O, reference_X_OH) -> np.ndarray:
        """X_OH that closes the pads on two targets (in O; the first finger on T1) from the
        direction of a reference grasp: G_x along T1 - T2, G_z the reference's approach made
        orthogonal to it (turned about G_x from the reference's G_y when the reference
        approached along the new closing axis), G's origin at the targets' midpoint."""
        from drake_grasp._validation import as_finite_array

        targets = as_finite_array(targets_O, "contact_targets", (2, 3))
        X_ref = as_finite_array(reference_X_OH, "reference_X_OH", (4, 4))
        x = targets[0] - targets[1]
        length = float(np.linalg.norm(x))
        if not length > 0.0:
            raise GraspInputError(f"the two contact targets coincide: {targets.tolist()}")
        x /= length
        R_OG_ref = X_ref[:3, :3] @ self.X_HG[:3, :3]
        z = R_OG_ref[:, 2] - (R_OG_ref[:, 2] @ x) * x
        if np.linalg.norm(z) < 1e-6:
            z = R_OG_ref[:, 1] - (R_OG_ref[:, 1] @ x) * x
        z /= np.linalg.norm(z)
        X_OG = np.eye(4)
        X_OG[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        X_OG[:3, 3] = 0.5 * (targets[0] + targets[1])
        return X_OG @ np.linalg.inv(self.X_HG)


def _angle_deg(a, b) -> float:
    cosine = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(max(-1.0, min(1.0, cosine))))


def model_url(description, folder: Path | None) -> str:
    """The URL of a description's ``model`` (a path relative to ``folder``, the description
    file's, becomes a ``file://`` URL); GraspInputError when it names none."""
    model = description.model
    if not model:
        raise GraspInputError("model: the description names no model file")
    if model.startswith(("package://", "file://")):
        return model
    # A path becomes a file:// URL (what the scene's model directives take).
    path = Path(model).expanduser()
    if not path.is_absolute():
        path = (folder or Path.cwd()) / path
    return f"file://{path.resolve()}"


class _Kinematics:
    """Drake's parse of the model: body poses in H at given finger joint values."""

    def __init__(self, url: str, base_body: str):
        from pydrake.geometry import SceneGraph
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import DiscreteContactApproximation, MultibodyPlant

        from drake_grasp.model_io.packages import configure_parser, resolve_url

        self.plant = MultibodyPlant(time_step=1e-3)
        self.scene_graph = SceneGraph()  # the geometries' proximity properties (pads)
        self.plant.RegisterAsSourceForSceneGraph(self.scene_graph)
        # SAP: a model's coupler constraints (drake:mimic) need it.
        self.plant.set_discrete_contact_approximation(DiscreteContactApproximation.kSap)
        parser = configure_parser(Parser(self.plant))
        try:
            (self.instance,) = parser.AddModels(str(resolve_url(url)))
        except (RuntimeError, ValueError) as exc:
            raise GraspInputError(f"model: Drake cannot load {url!r}: {exc}") from None
        self.plant.Finalize()
        if not self.plant.HasBodyNamed(base_body, self.instance):
            raise GraspInputError(f"base_body: the model {url!r} has no body {base_body!r}")
        base = self.plant.GetBodyByName(base_body, self.instance)
        if not base.is_floating_base_body():
            raise GraspInputError(
                f"base_body: {base_body!r} is not free in {url!r} (a joint holds it): the "
                "scene's palm carriage drives a free base body"
            )
        self.base = base.body_frame()
        self.context = self.plant.CreateDefaultContext()

    def compliant_hydroelastic(self, body: str) -> dict[str, bool]:
        """Per collision geometry of ``body`` (by its name in the model): True when Drake's
        parse made it compliant hydroelastic (``drake:compliant_hydroelastic``: a compliance
        type and a hydroelastic modulus; a rigid one has no modulus)."""
        plant, inspector = self.plant, self.scene_graph.model_inspector()
        found = {}
        for geometry in plant.GetCollisionGeometriesForBody(
            plant.GetBodyByName(body, self.instance)
        ):
            properties = inspector.GetProximityProperties(geometry)
            soft = properties.HasProperty("hydroelastic", "compliance_type") and (
                properties.HasProperty("hydroelastic", "hydroelastic_modulus")
            )
            found[inspector.GetName(geometry).rsplit("::", 1)[-1]] = bool(soft)
        return found

    def is_actuated(self, joint_name: str) -> bool:
        """True when Drake's parse gives the joint an actuator (the driver's squeeze goes
        through it)."""
        plant = self.plant
        if not plant.HasJointNamed(joint_name, self.instance):
            return False
        joint = plant.GetJointByName(joint_name, self.instance).index()
        actuators = plant.GetJointActuatorIndices(self.instance)
        return any(plant.get_joint_actuator(a).joint().index() == joint for a in actuators)

    def X_HB(self, body: str, q: dict[str, float]) -> np.ndarray:
        plant, context = self.plant, self.context
        for index in plant.GetJointIndices(self.instance):
            joint = plant.get_joint(index)
            if joint.type_name() == "prismatic":
                joint.set_translation(context, q.get(joint.name(), 0.0))
        frame = plant.GetBodyByName(body, self.instance).body_frame()
        return plant.CalcRelativeTransform(context, self.base, frame).GetAsMatrix4()


def _pads(facts, finger: FingerDescription, body: str, where: str) -> np.ndarray:
    """The bounding points (in the finger body's frame) of the finger's pad geometries."""
    link = facts.link(body)
    pattern = finger.pads or ".*"
    try:
        regex = re.compile(pattern)
    except re.error as exc:
        raise GraspInputError(
            f"{where}.pads: {pattern!r} is not a regular expression: {exc}"
        ) from None
    from drake_grasp.model_io.facts import geometry_points

    pads = [g for g in link.collisions if regex.fullmatch(g.name)]
    if not pads:
        names = [g.name for g in link.collisions]
        raise GraspInputError(
            f"{where}.pads: no collision geometry of {body!r} matches {pattern!r} ({names})"
        )
    return np.vstack([geometry_points(g, facts.path) for g in pads]), [g.name for g in pads]


def describe(description: HandDescription, folder: Path | None = None, path: str = ""):
    """The :class:`DescribedHand` of ``description`` (``folder``: where a relative ``model``
    path starts), every fact read from the model and checked (module docstring);
    GraspInputError naming the field that disagrees with the model."""
    from drake_grasp.model_io.sdf import read_sdf

    check_family(description.family)
    if description.family != "prismatic":
        raise GraspInputError(
            f"family: describe() builds the prismatic family, not {description.family!r} "
            "(load its description file with load_hand)"
        )
    if not description.name:
        raise GraspInputError("name: the description names no hand")
    if len(description.fingers) != 2:
        raise GraspInputError(
            f"fingers: the prismatic family has two fingers, got {len(description.fingers)}"
        )
    try:
        model = ContactModel(description.contact_model)
    except ValueError:
        raise GraspInputError(
            f"contact_model: {description.contact_model!r}; expected one of "
            f"{[m.value for m in ContactModel if m is not ContactModel.FRICTIONLESS]}"
        ) from None
    url = model_url(description, folder)
    facts = read_sdf(url)
    if description.base_body not in facts.links:
        raise GraspInputError(
            f"base_body: the model has no link {description.base_body!r} ({sorted(facts.links)})"
        )
    kinematics = _Kinematics(url, description.base_body)
    joints, bodies, signs, ends, efforts, points, compliant = [], [], [], [], [], [], []
    for i, finger in enumerate(description.fingers):
        where = f"fingers[{i}]"
        if finger.joint not in facts.joints:
            raise GraspInputError(
                f"{where}.joint: the model has no joint {finger.joint!r} ({sorted(facts.joints)})"
            )
        joint = facts.joint(finger.joint)
        if joint.type != "prismatic":
            raise GraspInputError(f"{where}.joint: {finger.joint!r} is {joint.type}, not prismatic")
        if joint.lower == 0.0 and joint.upper > 0.0 and np.isfinite(joint.upper):
            open_q = joint.upper
        elif joint.upper == 0.0 and joint.lower < 0.0 and np.isfinite(joint.lower):
            open_q = joint.lower
        else:
            raise GraspInputError(
                f"{where}.joint: {finger.joint!r} ranges over [{joint.lower:g}, {joint.upper:g}];"
                " the prismatic family needs a finite range ending at 0 (the closed end)"
            )
        if not (np.isfinite(joint.effort) and joint.effort > 0.0):
            raise GraspInputError(
                f"{where}.joint: {finger.joint!r} has no finite positive effort limit "
                f"({joint.effort:g}): the squeeze's limit is read from it"
            )
        if not kinematics.is_actuated(finger.joint):
            raise GraspInputError(
                f"{where}.joint: Drake gives {finger.joint!r} no actuator, so nothing can "
                "squeeze with it: in an SDF the joint needs an <effort> limit, in a URDF a "
                "<transmission> with an <actuator> naming it (docs/hands.md)"
            )
        body = finger.body or joint.child
        if body not in facts.links:
            raise GraspInputError(f"{where}.body: the model has no link {body!r}")
        joints.append(finger.joint)
        bodies.append(body)
        signs.append(1.0 if open_q > 0 else -1.0)
        ends.append(open_q)
        efforts.append(float(joint.effort))
        finger_points, pad_names = _pads(facts, finger, body, where)
        points.append(finger_points)
        soft = kinematics.compliant_hydroelastic(body)
        compliant.append([soft.get(name, False) for name in pad_names])

    def pad_points_H(i: int, q: dict[str, float]) -> np.ndarray:
        X = kinematics.X_HB(bodies[i], q)
        return points[i] @ X[:3, :3].T + X[:3, 3]

    closed = [pad_points_H(i, {}) for i in range(2)]
    centres = [p.mean(axis=0) for p in closed]
    openings = []
    for i in range(2):
        moved = pad_points_H(i, {joints[i]: ends[i]}).mean(axis=0) - centres[i]
        travel = abs(ends[i])
        if abs(float(np.linalg.norm(moved)) - travel) > 1e-6 + 1e-6 * travel:
            raise GraspInputError(
                f"fingers[{i}].body: {bodies[i]!r} moves {np.linalg.norm(moved):.6g} m over "
                f"{joints[i]!r}'s travel {travel:g} m: its pads do not ride on that joint"
            )
        openings.append(moved / np.linalg.norm(moved))
    x = openings[0]
    if _angle_deg(openings[1], -x) > ANGLE_TOLERANCE_DEG:
        raise GraspInputError(
            f"fingers[1].joint: {joints[1]!r} opens along {np.round(openings[1], 4).tolist()} "
            f"in H, not opposite fingers[0] ({np.round(x, 4).tolist()})"
        )
    centre = 0.5 * (centres[0] + centres[1])
    across = centres[0] - centres[1]
    off_axis = float(np.linalg.norm(across - (across @ x) * x))
    if off_axis > FACE_TOLERANCE:
        raise GraspInputError(
            f"fingers: the pad centres are {off_axis * 1e3:.2f} mm apart across the closing "
            "axis (they must face each other)"
        )
    faces = []
    for i, sign in enumerate((1.0, -1.0)):
        face = float(np.min((closed[i] - centre) @ (sign * x)))
        if abs(face) > FACE_TOLERANCE:
            raise GraspInputError(
                f"fingers[{i}].pads: at q = 0 the pad face is {face * 1e3:.2f} mm from the "
                "grasp centre; the prismatic family needs the closed pads to meet there"
            )
        faces.append(face)
    X_HG = _grasp_frame(description, centre, x)
    flags = [flag for finger in compliant for flag in finger]
    if any(flags) and not all(flags):
        i = next(i for i, finger in enumerate(compliant) if not all(finger) or not any(finger))
        raise GraspInputError(
            f"fingers[{i}].pads: some pads are compliant hydroelastic "
            "(drake:compliant_hydroelastic) and some not: the scene makes the object rigid "
            "hydroelastic for compliant pads, so they must all be or none"
        )
    squeeze = description.standin_squeeze_range
    max_force = min(efforts)
    if squeeze and (len(squeeze) != 2 or not 0.0 < squeeze[0] <= squeeze[1] <= max_force):
        raise GraspInputError(
            f"standin_squeeze_range: {squeeze} must be [low, high] with 0 < low <= high <= "
            f"the force limit {max_force:g} N"
        )
    squeeze = squeeze or [f * max_force for f in STANDIN_SQUEEZE_FRACTIONS]
    labels = tuple(f.label or f"finger{i}" for i, f in enumerate(description.fingers))
    R_HG = X_HG[:3, :3]
    return DescribedHand(
        model_url=url,
        finger_joints=tuple(joints),
        finger_bodies=tuple(bodies),
        finger_length=float(np.linalg.norm(X_HG[:3, 3])),
        finger_travel=float(min(abs(e) for e in ends)),
        max_force=float(max_force),
        contact_model=model,
        name=description.name,
        opening_axes=tuple(tuple(float(v) for v in s * R_HG[:, 0]) for s in (1.0, -1.0)),
        finger_labels=labels,
        base_body=description.base_body,
        finger_signs=tuple(signs),
        grasp_frame=tuple(tuple(float(v) for v in row) for row in X_HG),
        description_path=path,
        pad_face_offset=float(np.mean(faces)),
        standin_squeeze=(float(squeeze[0]), float(squeeze[1])),
        conventions=_conventions(description.pose_conventions),
        compliant_pads=all(flags),
    )


def _conventions(conventions: dict) -> tuple:
    """The description's pose conventions, each X_HA checked to be a rigid transform."""
    checked = []
    for name, rows in sorted(conventions.items()):
        X = np.asarray(rows, dtype=float)
        R = X[:3, :3] if X.shape == (4, 4) else np.zeros((3, 3))
        rigid = np.allclose(R.T @ R, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0
        if X.shape != (4, 4) or not rigid or not np.allclose(X[3], [0, 0, 0, 1]):
            raise GraspInputError(
                f"pose_conventions.{name}: X_HA must be a 4 x 4 rigid transform, got {rows}"
            )
        checked.append((str(name), tuple(tuple(float(v) for v in row) for row in X)))
    return tuple(checked)


def _grasp_frame(description: HandDescription, centre: np.ndarray, x: np.ndarray) -> np.ndarray:
    """X_HG from the pads (origin ``centre``, x ``x``) and the description's approach, or the
    description's X_HG checked against them."""
    if description.X_HG:
        X = np.asarray(description.X_HG, dtype=float)
        if X.shape != (4, 4) or not np.allclose(X[3], [0, 0, 0, 1]):
            raise GraspInputError(f"X_HG: must be four rows of four numbers, got {X.tolist()}")
        R = X[:3, :3]
        if not (np.allclose(R.T @ R, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0):
            raise GraspInputError(f"X_HG: its rotation is not a rotation matrix: {R.tolist()}")
        if _angle_deg(R[:, 0], x) > ANGLE_TOLERANCE_DEG:
            raise GraspInputError(
                f"X_HG: its x {R[:, 0].tolist()} is not the closing axis towards fingers[0] "
                f"({np.round(x, 6).tolist()})"
            )
        gap = float(np.linalg.norm(X[:3, 3] - centre))
        if gap > FACE_TOLERANCE:
            raise GraspInputError(
                f"X_HG: its origin is {gap * 1e3:.2f} mm from the pads' midpoint "
                f"{np.round(centre, 6).tolist()}"
            )
        return X
    if description.approach_H:
        if len(description.approach_H) != 3:
            raise GraspInputError(f"approach_H: three numbers, got {description.approach_H}")
        z = np.asarray(description.approach_H, dtype=float)
        if not np.linalg.norm(z) > 0 or abs(90.0 - _angle_deg(z, x)) > ANGLE_TOLERANCE_DEG:
            raise GraspInputError(
                f"approach_H: {description.approach_H} must be orthogonal to the closing axis "
                f"{np.round(x, 6).tolist()}"
            )
        source = "approach_H"
    else:
        z = centre.copy()
        source = "the direction from H's origin to the pads (give approach_H)"
    z = z - (z @ x) * x
    if not np.linalg.norm(z) > 1e-6:
        raise GraspInputError(f"approach_H: {source} is along the closing axis")
    z /= np.linalg.norm(z)
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    X[:3, 3] = centre
    return X


def read_description(path) -> HandDescription:
    """The :class:`HandDescription` in the YAML file ``path`` (typed; GraspInputError naming
    the file and the field)."""
    from drake_grasp.typed_config import load_yaml

    return load_yaml(path, HandDescription)


def check_family(family: str) -> None:
    """GraspInputError naming the field unless ``family`` is one of :data:`FAMILIES`."""
    if family not in FAMILIES:
        raise GraspInputError(
            f"family: unknown closing family {family!r}; expected one of "
            f"{list(FAMILIES)} (a new family needs Python: docs/hands.md)"
        )


def is_description_path(spec) -> bool:
    """True when the hand spec ``spec`` names a description file (ends in .yaml / .yml)."""
    return isinstance(spec, str | Path) and str(spec).lower().endswith((".yaml", ".yml"))


__all__ = [
    "DescribedHand",
    "FingerDescription",
    "HandDescription",
    "check_family",
    "describe",
    "is_description_path",
    "model_url",
    "read_description",
]
