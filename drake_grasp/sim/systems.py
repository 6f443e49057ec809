"""Drake LeafSystems that close the loop between the simulated hand and the grasp maths.

Three systems, each testable alone (``CreateDefaultContext`` / ``FixValue`` / ``Eval``):

* :class:`FingerContactSensor` turns the plant's ``ContactResults`` into one
  :class:`FingerContact` per finger, expressed in the object frame O (the frame every other
  module of drake_grasp works in).
* :class:`GraspForceController` re-solves the grasp-force optimisation of thesis chapter 4
  (4.14-4.25) for the measured contacts at a fixed rate and commands the minimal normal force
  per finger times ``1 + margin``.
* :class:`ResidualGraspController` runs one step of the position controllers of thesis
  chapter 3 (Algorithms 1-2, the switching controller 3.4) per period on the object's shape
  model and turns the two contact targets into a parallel-jaw gripper pose and opening
  (:func:`gripper_command_from_targets`).

Frames (monogram notation): W world, O object (origin at the centre of mass), P palm,
C contact. ``X_WO`` is the object's pose in W; ``p_OC`` a contact point in O; ``R_OW`` the
rotation taking W components to O components.

Only this module, ``scene.py`` and ``simulation.py`` import ``pydrake.systems`` /
``pydrake.multibody`` (GUIDE section 1).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.multibody.tree import RigidBody
from pydrake.systems.framework import LeafSystem

from drake_grasp._validation import as_finite_array, as_nonnegative_float
from drake_grasp.errors import GraspInputError, InfeasibleGraspError
from drake_grasp.mechanics.contact import Contact, ContactModel
from drake_grasp.mechanics.grasp import Grasp
from drake_grasp.position.state import PHASE_NAMES

__all__ = [
    "ContactPoints",
    "FingerContact",
    "FingerContactSensor",
    "GraspForceController",
    "ParallelJawGeometry",
    "ResidualGraspController",
    "gripper_command_from_targets",
    "summarize_finger_contacts",
]


# --------------------------------------------------------------------------------------------
# Contact sensing
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ContactPoints:
    """The individual contact points of one finger with the object, in frame O.

    One row per point pair (point contact) or hydroelastic contact surface (its centroid and
    area-weighted mean normal), in the order Drake reports them.

    Attributes:
        positions: (k, 3) contact points p_OCk [m].
        normals: (k, 3) the object's OUTWARD unit normals n_k at the points.
        normal_forces: (k,) compressive normal forces f_nk = max(0, -F_k . n_k) [N].
        forces: (k, 3) the forces F_k the finger applies to the object at the points [N].

    The finger's totals in :class:`FingerContact` are ``force = forces.sum(0)`` and (for a
    flat pad, all n_k equal) ``normal_force = normal_forces.sum()``.
    """

    positions: np.ndarray
    normals: np.ndarray
    normal_forces: np.ndarray
    forces: np.ndarray

    @classmethod
    def empty(cls) -> ContactPoints:
        """No contact points."""
        return cls(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)))

    def __len__(self) -> int:
        return len(self.normal_forces)

    def to_contacts(
        self, model: ContactModel = ContactModel.POINT_WITH_FRICTION, min_force: float = 0.0
    ) -> list[Contact]:
        """One :class:`drake_grasp.mechanics.contact.Contact` per point whose normal force exceeds
        ``min_force`` [N] (point contact with friction by default: each sphere of a pad
        touches the object at a point)."""
        return [
            Contact(p, n, model)
            for p, n, f in zip(self.positions, self.normals, self.normal_forces)
            if f > min_force
        ]


@dataclass(frozen=True, eq=False)
class FingerContact:
    """What one finger does to the object, summed over all its contact points, in frame O.

    Attributes:
        position: p_OC (3,) [m], the mean of the finger's contact points weighted by each
            point's compressive normal force (uniform weights if all are zero). NaN when the
            finger is not in contact.
        normal: (3,) the object's OUTWARD unit surface normal at the finger, the
            force-weighted mean of the geometry normals of the finger's contact points
            (point pairs: the penetration normal; hydroelastic: the area-weighted face
            normals of the contact surface), re-normalised. NaN when not in contact.
        normal_force: f_n >= 0 [N], the compressive component of the finger's total force
            on the object, ``f_n = max(0, -F . n)``.
        tangential_force: f_t (3,) [N], ``F - (F . n) n``, the part of the total force in
            the tangent plane (friction).
        force: F (3,) [N], the finger's total contact force on the object, in O.
        in_contact: True when the finger has at least one contact with the object and
            ``normal_force`` exceeds the sensor's force threshold.
        num_points: the number of point pairs plus hydroelastic contact surfaces between
            the finger's bodies and the object.
        points: the individual contacts (:class:`ContactPoints`, ``num_points`` rows) that
            the summary above reduces; empty when not in contact.
    """

    position: np.ndarray
    normal: np.ndarray
    normal_force: float
    tangential_force: np.ndarray
    force: np.ndarray
    in_contact: bool
    num_points: int
    points: ContactPoints = field(default_factory=ContactPoints.empty)

    @classmethod
    def none(cls) -> FingerContact:
        """The reading of a finger that does not touch the object."""
        nan3 = np.full(3, np.nan)
        return cls(nan3, nan3.copy(), 0.0, np.zeros(3), np.zeros(3), False, 0)

    def to_contact(self, model: ContactModel = ContactModel.SOFT_FINGER) -> Contact:
        """This reading as a :class:`drake_grasp.mechanics.contact.Contact` (position, normal)."""
        if not self.in_contact:
            raise GraspInputError(f"finger is not in contact (num_points={self.num_points})")
        return Contact(self.position, self.normal, model)


def summarize_finger_contacts(
    contact_results: ContactResults,
    X_WO: RigidTransform,
    object_index,
    finger_indices: Sequence[set],
    geometry_to_body: dict | None = None,
    force_threshold: float = 0.0,
) -> list[FingerContact]:
    """Reduce ``contact_results`` to one :class:`FingerContact` per finger, in frame O.

    For each contact k between a body of finger i and the object let ``F_k`` be the force on
    the OBJECT, ``p_k`` its point and ``n_k`` the object's outward normal there (all in W):

    * point pairs: ``contact_force()`` is f_Bc_W, the force on body B, and
      ``point_pair().nhat_BA_W`` points out of B into A, so if the object is B then
      ``F = f_Bc_W, n = nhat_BA_W``, else ``F = -f_Bc_W, n = -nhat_BA_W``;
    * hydroelastic contacts: ``F_Ac_W()`` is the force on body A (geometry M) at the
      surface centroid, and face normals point out of N into M, so the object's normal is
      the area-weighted mean face normal, negated when the object is A.

    Then with weights ``w_k = max(0, -F_k . n_k)`` (uniform when all vanish):
    ``F = sum F_k``, ``p = sum w_k p_k / sum w_k``, ``n = normalise(sum w_k n_k)``,
    ``f_n = max(0, -F . n)``, ``f_t = F - (F . n) n``; everything is rotated into O with
    ``R_OW`` and points are mapped with ``X_OW``. The individual ``(p_k, n_k, w_k, F_k)``,
    in O, are kept in ``FingerContact.points`` (:class:`ContactPoints`).

    Args:
        contact_results: the plant's ContactResults.
        X_WO: the object's pose in W.
        object_index: the object's BodyIndex.
        finger_indices: one set of BodyIndex per finger.
        geometry_to_body: GeometryId -> BodyIndex for every collision geometry of the
            object and the fingers (needed only for hydroelastic contacts).
        force_threshold: a finger is ``in_contact`` when ``f_n > force_threshold``.
    """
    num_fingers = len(finger_indices)
    object_key = int(object_index)
    owner = {}  # int(BodyIndex) -> finger; ints hash and compare much faster than BodyIndex
    for finger, indices in enumerate(finger_indices):
        for index in indices:
            owner[int(index)] = finger
    entries = [[] for _ in range(num_fingers)]  # per finger: (F_W, p_W, n_W) as lists

    for k in range(contact_results.num_point_pair_contacts()):
        info = contact_results.point_pair_contact_info(k)
        body_a, body_b = int(info.bodyA_index()), int(info.bodyB_index())
        if body_b == object_key and body_a in owner:
            sign, finger = 1.0, owner[body_a]
        elif body_a == object_key and body_b in owner:
            sign, finger = -1.0, owner[body_b]
        else:
            continue
        f = info.contact_force().tolist()
        n = info.point_pair().nhat_BA_W.tolist()
        entries[finger].append(
            (
                [sign * f[0], sign * f[1], sign * f[2]],
                info.contact_point().tolist(),
                [sign * n[0], sign * n[1], sign * n[2]],
            )
        )

    if geometry_to_body:
        for k in range(contact_results.num_hydroelastic_contacts()):
            info = contact_results.hydroelastic_contact_info(k)
            surface = info.contact_surface()
            body_a = geometry_to_body.get(surface.id_M())
            body_b = geometry_to_body.get(surface.id_N())
            body_a = None if body_a is None else int(body_a)
            body_b = None if body_b is None else int(body_b)
            if body_b == object_key and body_a in owner:
                sign, finger = -1.0, owner[body_a]  # the force on A is minus the object's
                normal_sign = 1.0  # face normals point out of N (the object)
            elif body_a == object_key and body_b in owner:
                sign, finger = 1.0, owner[body_b]
                normal_sign = -1.0
            else:
                continue
            normal_W = np.zeros(3)
            for face in range(surface.num_faces()):
                normal_W += surface.area(face) * surface.face_normal(face)
            norm = float(np.linalg.norm(normal_W))
            if norm < 1e-15:
                continue
            entries[finger].append(
                (
                    (sign * info.F_Ac_W().translational()).tolist(),
                    surface.centroid().tolist(),
                    (normal_sign / norm * normal_W).tolist(),
                )
            )

    R_WO = X_WO.rotation().matrix()
    p_WO = X_WO.translation()
    readings = []
    for finger_entries in entries:
        if not finger_entries:
            readings.append(FingerContact.none())
            continue
        weights = [
            max(0.0, -(F[0] * n[0] + F[1] * n[1] + F[2] * n[2])) for F, _, n in finger_entries
        ]
        weights_raw = weights
        total = sum(weights)
        if total <= 1e-12:
            weights, total = [1.0] * len(finger_entries), float(len(finger_entries))
        F_W = np.array([e[0] for e in finger_entries]).sum(axis=0)
        w = np.array(weights) / total
        point_W = w @ np.array([e[1] for e in finger_entries])
        normal_W = w @ np.array([e[2] for e in finger_entries])
        norm = float(np.linalg.norm(normal_W))
        if norm > 1e-12:
            normal_W = normal_W / norm
        else:  # opposing normals cancel: keep the most loaded point's
            normal_W = np.array(finger_entries[int(np.argmax(weights))][2])
        # R_OW = R_WO^T: components in O are R_WO^T times components in W
        force_O = F_W @ R_WO
        normal_O = normal_W @ R_WO
        along = float(force_O @ normal_O)
        normal_force = max(0.0, -along)
        forces_W = np.array([e[0] for e in finger_entries])
        points = ContactPoints(
            positions=(np.array([e[1] for e in finger_entries]) - p_WO) @ R_WO,
            normals=np.array([e[2] for e in finger_entries]) @ R_WO,
            normal_forces=np.array(weights_raw),
            forces=forces_W @ R_WO,
        )
        readings.append(
            FingerContact(
                position=(point_W - p_WO) @ R_WO,
                normal=normal_O,
                normal_force=normal_force,
                tangential_force=force_O - along * normal_O,
                force=force_O,
                in_contact=normal_force > force_threshold,
                num_points=len(finger_entries),
                points=points,
            )
        )
    return readings


def _as_body_groups(finger_bodies) -> list[list]:
    if isinstance(finger_bodies, (str, bytes)) or not isinstance(finger_bodies, Sequence):
        raise GraspInputError(
            f"finger_bodies must be a list (one per finger) of lists of bodies, got "
            f"{finger_bodies!r}"
        )
    groups = []
    for i, group in enumerate(finger_bodies):
        if not isinstance(group, Sequence) or isinstance(group, (str, bytes)):
            group = [group]  # a single body for this finger
        if len(group) == 0:
            raise GraspInputError(f"finger_bodies[{i}] is empty")
        groups.append(list(group))
    if not groups:
        raise GraspInputError("finger_bodies must name at least one finger, got none")
    return groups


class FingerContactSensor(LeafSystem):
    """Per-finger contact position, outward normal and forces, in the object frame O.

    .. pydrake_system::

        name: FingerContactSensor
        input_ports:
        - contact_results
        - state
        output_ports:
        - finger_contacts
        - finger_normal_forces
        - object_pose

    ``contact_results`` takes ``plant.get_contact_results_output_port()`` (abstract
    ContactResults, point pairs and hydroelastic contacts); ``state`` takes
    ``plant.get_state_output_port()``. The object's pose X_WO is computed from the state
    with a private plant context owned by this system (robust for any joint structure of
    the object: free body, welded, or on joints) and also published on ``object_pose``
    (abstract RigidTransform) for the controllers. ``finger_contacts`` is an abstract
    ``list[FingerContact]`` (see :func:`summarize_finger_contacts` for the maths), each
    carrying its finger's individual contact points in ``points`` (:class:`ContactPoints`:
    positions, outward normals, normal forces and forces in O, one row per point pair or
    hydroelastic surface), ``finger_normal_forces`` the vector of the fingers'
    ``normal_force`` [N].

    Args:
        plant: the finalized MultibodyPlant (registered with a SceneGraph if hydroelastic
            contacts must be read).
        object_body: the object's body.
        finger_bodies: one entry per finger, each a list of bodies (or a single body)
            whose contacts with ``object_body`` count for that finger.
        force_threshold: ``in_contact`` requires ``normal_force > force_threshold`` [N].
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        object_body: RigidBody,
        finger_bodies: Sequence[Sequence[RigidBody] | RigidBody],
        force_threshold: float = 1e-6,
    ):
        LeafSystem.__init__(self)
        if not plant.is_finalized():
            raise GraspInputError("plant must be finalized before building FingerContactSensor")
        groups = _as_body_groups(finger_bodies)
        self._plant = plant
        self._object_body = object_body
        self._object_index = object_body.index()
        self._finger_indices = [{body.index() for body in group} for group in groups]
        seen = set()
        for i, indices in enumerate(self._finger_indices):
            if self._object_index in indices:
                raise GraspInputError(f"finger_bodies[{i}] contains the object body")
            if seen & indices:
                raise GraspInputError(f"finger_bodies[{i}] shares a body with another finger")
            seen |= indices
        self._force_threshold = as_nonnegative_float(force_threshold, "force_threshold")
        self._geometry_to_body = {}
        if plant.geometry_source_is_registered():
            for body in [object_body, *[b for group in groups for b in group]]:
                for geometry_id in plant.GetCollisionGeometriesForBody(body):
                    self._geometry_to_body[geometry_id] = body.index()
        self._plant_context = plant.CreateDefaultContext()
        self.num_fingers = len(groups)

        self._contact_results_port = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults())
        )
        self._state_port = self.DeclareVectorInputPort("state", plant.num_multibody_states())
        self._object_pose_port = self.DeclareAbstractOutputPort(
            "object_pose", lambda: AbstractValue.Make(RigidTransform()), self.CalcObjectPose
        )
        self._finger_contacts_port = self.DeclareAbstractOutputPort(
            "finger_contacts",
            lambda: AbstractValue.Make([FingerContact.none()] * self.num_fingers),
            self.CalcFingerContacts,
        )
        self._normal_forces_port = self.DeclareVectorOutputPort(
            "finger_normal_forces", self.num_fingers, self.CalcFingerNormalForces
        )

    def get_contact_results_input_port(self):
        return self._contact_results_port

    def get_state_input_port(self):
        return self._state_port

    def get_finger_contacts_output_port(self):
        return self._finger_contacts_port

    def get_finger_normal_forces_output_port(self):
        return self._normal_forces_port

    def get_object_pose_output_port(self):
        return self._object_pose_port

    def CalcObjectPose(self, context, output):
        state = self._state_port.Eval(context)
        self._plant.SetPositionsAndVelocities(self._plant_context, state)
        X_WO = self._plant.EvalBodyPoseInWorld(self._plant_context, self._object_body)
        output.set_value(RigidTransform(X_WO))

    def CalcFingerContacts(self, context, output):
        contact_results = self._contact_results_port.Eval(context)
        X_WO = self._object_pose_port.Eval(context)
        output.set_value(
            summarize_finger_contacts(
                contact_results,
                X_WO,
                self._object_index,
                self._finger_indices,
                self._geometry_to_body,
                self._force_threshold,
            )
        )

    def CalcFingerNormalForces(self, context, output):
        readings = self._finger_contacts_port.Eval(context)
        output.SetFromVector([reading.normal_force for reading in readings])


# --------------------------------------------------------------------------------------------
# Force control (thesis chapter 4)
# --------------------------------------------------------------------------------------------


class GraspForceController(LeafSystem):
    """Minimal finger normal forces for the measured grasp, times ``1 + margin``.

    .. pydrake_system::

        name: GraspForceController
        input_ports:
        - finger_contacts
        - object_pose
        - external_wrench (optional)
        output_ports:
        - finger_force
        - optimal_force
        - solve_ok

    Every ``period`` seconds (a periodic discrete update, the first at t = ``period``) the
    measured contacts (``finger_contacts``, the abstract ``list[FingerContact]`` of
    :class:`FingerContactSensor`) give the grasp matrix G (2.14, 2.22) of their positions
    and outward normals (:meth:`grasp_matrix`, equal to :meth:`grasp`'s
    ``Grasp.grasp_matrix()``) and the external wrench on the object at its centre of mass,
    in O, is

        w_ext = [m R_OW g_W ; 0] + w_extra,    g_W = (0, 0, -gravity),

    with R_OW from ``object_pose`` (abstract RigidTransform X_WO) and ``w_extra`` the optional
    ``external_wrench`` input (6, [force; torque] in O at the centre of mass; zero when not
    connected). A :class:`~drake_grasp.force.optimizer.GraspForceOptimizer`, built once in
    the constructor (not one program per update), solves the force optimisation 4.25
    (soft fingers, exact Lorentz cones by default) for ``G f = -w_ext``; the command is

        finger_force_i = clip((1 + margin) f*_n,i, min_force, max_force),

    the safety factor of the thesis' discussion (ch. 6: the optimum lies on the cone
    boundary, so a real hand needs a margin). ``optimal_force`` is f*_n itself and
    ``solve_ok`` is [1] after a successful solve, [0] otherwise.

    The command is discrete state: if a finger is not in contact, or the optimiser raises
    :class:`~drake_grasp.errors.InfeasibleGraspError` (or the measured contacts are
    degenerate), the LAST GOOD command is held and ``solve_ok`` drops to 0. Before the first
    successful solve the command is ``initial_force``.

    Args:
        num_fingers: the number of fingers (contacts) n_c.
        object_mass: m [kg].
        friction: mu of the contacts.
        torsional_friction: gamma [m] of the soft-finger model (4.22); with gamma = 0 and
            ``model=None`` the point-with-friction model is used.
        margin: the relative safety margin (0.08 commands 1.08 f*).
        period: the update period [s].
        gravity: |g| [m/s^2], along -z of W.
        cone, edges, objective, solver: passed to ``GraspForceOptimizer`` (exact cone
            "lorentz" or linearised "pyramid" with ``edges`` edges; objective "l2" by
            default: 0.5 x^T x is strictly convex so the optimum is unique, and for a
            two-finger antipodal grasp its normal forces are the minimal m g / (2 mu);
            "seed" is the thesis' 0.5 x^T x + 1^T x of 4.14-4.15, "normal_sum" sum f_n).
        min_force, max_force: the command's bounds [N].
        initial_force: the command before the first solve, a scalar or one per finger;
            default the bound m g (1 + margin) / (n_c mu) of n_c fingers carrying the
            weight by friction alone (exact for a horizontal antipodal grasp), clipped.
        center_of_mass: p_O,com, where gravity acts and torques are taken (default origin).
        model: the contact model (default soft finger if gamma > 0, else point with friction).
    """

    def __init__(
        self,
        num_fingers: int,
        object_mass: float,
        friction: float,
        torsional_friction: float = 0.0,
        margin: float = 0.08,
        period: float = 0.01,
        gravity: float = 9.81,
        cone: str = "lorentz",
        edges: int = 32,
        min_force: float = 0.0,
        max_force: float = 200.0,
        initial_force=None,
        objective: str = "l2",
        solver: str = "clarabel",
        center_of_mass=(0.0, 0.0, 0.0),
        model: ContactModel | None = None,
    ):
        LeafSystem.__init__(self)
        from drake_grasp.force import optimizer as force_optimization

        # Failures that hold the last good command: no admissible forces, degenerate
        # readings, and a solver answer that fails the optimiser's residual check.
        self._solve_failures = (
            InfeasibleGraspError,
            GraspInputError,
            getattr(force_optimization, "InaccurateSolutionError", InfeasibleGraspError),
        )

        if isinstance(num_fingers, bool) or not isinstance(num_fingers, (int, np.integer)):
            raise GraspInputError(f"num_fingers must be an integer, got {num_fingers!r}")
        if num_fingers < 1:
            raise GraspInputError(f"num_fingers must be >= 1, got {num_fingers!r}")
        self.num_fingers = n = int(num_fingers)
        self._mass = as_nonnegative_float(object_mass, "object_mass")
        self._friction = as_nonnegative_float(friction, "friction")
        self._torsional_friction = as_nonnegative_float(torsional_friction, "torsional_friction")
        self._margin = as_nonnegative_float(margin, "margin")
        self._gravity = as_nonnegative_float(gravity, "gravity")
        period = as_nonnegative_float(period, "period")
        if period <= 0.0:
            raise GraspInputError(f"period must be > 0, got {period!r}")
        self.period = period
        self._min_force = as_nonnegative_float(min_force, "min_force")
        self._max_force = as_nonnegative_float(max_force, "max_force")
        if self._max_force < self._min_force:
            raise GraspInputError(
                f"max_force must be >= min_force, got {max_force!r} < {min_force!r}"
            )
        self._center_of_mass = as_finite_array(center_of_mass, "center_of_mass", (3,))
        if model is None:
            model = (
                ContactModel.SOFT_FINGER
                if self._torsional_friction > 0.0
                else ContactModel.POINT_WITH_FRICTION
            )
        self._model = Contact(np.zeros(3), (1.0, 0.0, 0.0), model).model  # validates
        self._optimizer = force_optimization.GraspForceOptimizer(
            num_contacts=n,
            model=self._model,
            cone=cone,
            edges=edges,
            objective=objective,
            solver=solver,
        )
        if initial_force is None:
            weight = self._mass * self._gravity
            bound = weight / (n * self._friction) if self._friction > 0 else self._max_force
            initial = np.full(n, bound * (1.0 + self._margin))
        else:
            initial = as_finite_array(initial_force, "initial_force")
            if initial.ndim > 1 or initial.size not in (1, n):
                raise GraspInputError(
                    f"initial_force must be a scalar or {n} values, got {initial_force!r}"
                )
            initial = np.broadcast_to(initial.reshape(-1), (n,)).astype(float)
        initial = np.clip(initial, self._min_force, self._max_force)
        self.initial_force = initial
        self.num_solves = 0  # diagnostics, counted over the life of the system
        self.num_failures = 0

        self._contacts_port = self.DeclareAbstractInputPort(
            "finger_contacts", AbstractValue.Make([FingerContact.none()] * n)
        )
        self._pose_port = self.DeclareAbstractInputPort(
            "object_pose", AbstractValue.Make(RigidTransform())
        )
        self._wrench_port = self.DeclareVectorInputPort("external_wrench", 6)
        self._command_index = self.DeclareDiscreteState(initial)
        self._optimal_index = self.DeclareDiscreteState(np.full(n, np.nan))
        self._ok_index = self.DeclareDiscreteState(np.zeros(1))
        self.DeclarePeriodicDiscreteUpdateEvent(period, period, self.UpdateForceCommand)
        self._command_port = self.DeclareStateOutputPort("finger_force", self._command_index)
        self._optimal_port = self.DeclareStateOutputPort("optimal_force", self._optimal_index)
        self._ok_port = self.DeclareStateOutputPort("solve_ok", self._ok_index)

    def get_finger_contacts_input_port(self):
        return self._contacts_port

    def get_object_pose_input_port(self):
        return self._pose_port

    def get_external_wrench_input_port(self):
        return self._wrench_port

    def get_finger_force_output_port(self):
        return self._command_port

    def get_optimal_force_output_port(self):
        return self._optimal_port

    def get_solve_ok_output_port(self):
        return self._ok_port

    def external_wrench(self, X_WO: RigidTransform, extra=None) -> np.ndarray:
        """w_ext = [m R_OW g_W; 0] (+ ``extra``), the wrench on the object at its centre of
        mass, in O (the right-hand side of 4.25 is -w_ext)."""
        R_OW = X_WO.rotation().inverse().matrix()
        wrench = np.zeros(6)
        wrench[:3] = self._mass * (R_OW @ np.array([0.0, 0.0, -self._gravity]))
        if extra is not None:
            wrench += as_finite_array(extra, "external_wrench", (6,))
        return wrench

    def _check_readings(self, contacts: Sequence[FingerContact]) -> None:
        if len(contacts) != self.num_fingers:
            raise GraspInputError(
                f"expected {self.num_fingers} finger contacts, got {len(contacts)}"
            )
        missing = [i for i, c in enumerate(contacts) if not c.in_contact]
        if missing:
            raise GraspInputError(f"fingers {missing} are not in contact")

    def grasp(self, contacts: Sequence[FingerContact]) -> Grasp:
        """The :class:`~drake_grasp.mechanics.grasp.Grasp` of these readings (all fingers in
        contact)."""
        self._check_readings(contacts)
        return Grasp(
            [c.to_contact(self._model) for c in contacts],
            self._friction,
            self._torsional_friction,
            self._center_of_mass,
        )

    def grasp_matrix(self, contacts: Sequence[FingerContact]) -> np.ndarray:
        """G = G~ B (2.14, 2.22) of these readings, the same matrix as
        ``self.grasp(contacts).grasp_matrix()`` (the tests check it) without building
        Contact objects, whose validation costs more than the solve at controller rates.

        For reading i with outward normal n_i, R_OC_i = [-n_i, t1_i, t2_i] (t1_i from
        :func:`drake_grasp.mechanics.contact.default_tangent`, t2_i = -n_i x t1_i) and
        r_i = p_i - p_com, the columns are [c; r_i x c] for c in the model's force axes and
        [0; -n_i] for the soft-finger torsion.
        """
        self._check_readings(contacts)
        cx, cy, cz = self._center_of_mass.tolist()
        frictionless = self._model is ContactModel.FRICTIONLESS
        soft = self._model is ContactModel.SOFT_FINGER
        columns = []  # scalar arithmetic: np.cross costs ~10 us per call at this size
        for index, reading in enumerate(contacts):
            p = np.asarray(reading.position, dtype=float)
            n = np.asarray(reading.normal, dtype=float)
            norm = float(np.linalg.norm(n)) if n.shape == (3,) else 0.0
            if p.shape != (3,) or not np.isfinite(p).all() or not (norm > 1e-12):
                raise GraspInputError(
                    f"finger {index} reading has an invalid position or normal: {reading!r}"
                )
            n0, n1, n2 = (n / norm).tolist()
            a = [-n0, -n1, -n2]  # the contact frame's x axis, -n
            b = _default_tangent(n0, n1, n2)
            c = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
            x, y, z = p[0] - cx, p[1] - cy, p[2] - cz
            for u0, u1, u2 in [a] if frictionless else [a, b, c]:
                columns.append([u0, u1, u2, y * u2 - z * u1, z * u0 - x * u2, x * u1 - y * u0])
            if soft:
                columns.append([0.0, 0.0, 0.0, a[0], a[1], a[2]])
        return np.array(columns).T

    def solve(self, contacts: Sequence[FingerContact], X_WO: RigidTransform, extra=None):
        """One solve of 4.25 for these readings: the ForceSolution (raises
        InfeasibleGraspError when no admissible forces exist, GraspInputError for readings
        that are not all in contact or are degenerate)."""
        return self._optimizer.solve_matrix(
            self.grasp_matrix(contacts),
            self.external_wrench(X_WO, extra),
            self._friction,
            self._torsional_friction,
        )

    def UpdateForceCommand(self, context, discrete_state):
        contacts = self._contacts_port.Eval(context)
        X_WO = self._pose_port.Eval(context)
        extra = self._wrench_port.Eval(context) if self._wrench_port.HasValue(context) else None
        self.num_solves += 1
        try:
            solution = self.solve(contacts, X_WO, extra)
        except self._solve_failures:
            self.num_failures += 1
            discrete_state.get_mutable_vector(self._ok_index).SetFromVector([0.0])
            return
        optimal = np.asarray(solution.normal_forces, dtype=float)
        command = np.clip((1.0 + self._margin) * optimal, self._min_force, self._max_force)
        discrete_state.get_mutable_vector(self._command_index).SetFromVector(command)
        discrete_state.get_mutable_vector(self._optimal_index).SetFromVector(optimal)
        discrete_state.get_mutable_vector(self._ok_index).SetFromVector([1.0])


# --------------------------------------------------------------------------------------------
# Position control through a parallel-jaw hand (thesis chapter 3)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ParallelJawGeometry:
    """Where a parallel-jaw hand's fingertips are relative to its palm frame P.

    Attributes:
        p_PF: the midpoint F between the two fingertip contact points, in P [m]. The
            default (0, 0, -0.1) is a Franka-hand-like 10 cm from palm to pad centres; the
            scene must pass its gripper model's value.
        reference_yaw: the yaw [rad] near which the palm yaw is chosen among its 2 pi
            equivalents (continuity for a revolute yaw joint), and the yaw used when the
            two targets are vertically aligned.

    The closing axis is P's y axis (:attr:`closing_axis`): finger 1 (at +y of P) goes to the
    first target, finger 2 (at -y) to the second.
    """

    p_PF: tuple[float, float, float] = (0.0, 0.0, -0.1)
    reference_yaw: float = 0.0

    def __post_init__(self):
        p = as_finite_array(self.p_PF, "p_PF", (3,))
        object.__setattr__(self, "p_PF", tuple(float(v) for v in p))
        object.__setattr__(
            self, "reference_yaw", float(as_finite_array(self.reference_yaw, "reference_yaw", ()))
        )

    @property
    def closing_axis(self) -> np.ndarray:
        """The fingers close along P's y axis."""
        return np.array([0.0, 1.0, 0.0])


def _default_tangent(n0: float, n1: float, n2: float) -> list[float]:
    """:func:`drake_grasp.mechanics.contact.default_tangent` in scalar arithmetic (same axis rule:
    the first coordinate axis least aligned with n, made orthogonal to n)."""
    magnitudes = (abs(n0), abs(n1), abs(n2))
    axis = magnitudes.index(min(magnitudes))
    along = (n0, n1, n2)[axis]
    t = [-along * n0, -along * n1, -along * n2]
    t[axis] += 1.0
    length = math.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
    return [t[0] / length, t[1] / length, t[2] / length]


def _as_transform(X, name: str) -> RigidTransform:
    if isinstance(X, RigidTransform):
        return X
    matrix = as_finite_array(X, name, (4, 4))
    try:
        return RigidTransform(matrix)
    except Exception as exc:  # pydrake raises RuntimeError for a non-rigid matrix
        raise GraspInputError(f"{name} is not a rigid transform: {X!r}") from exc


def gripper_command_from_targets(
    X_WO, targets_O, geometry: ParallelJawGeometry | None = None
) -> tuple[np.ndarray, float]:
    """The palm pose [x, y, z, yaw] in W and the opening that put the fingertips on the two
    contact targets.

    With T1, T2 the targets in W (``X_WO`` applied to ``targets_O``) and d = T1 - T2:

        yaw     = atan2(d_y, d_x) - pi/2       (so P_y = R_z(yaw) e_y is along d's
                                                horizontal part; wrapped to within pi of
                                                ``geometry.reference_yaw``)
        p_WP    = (T1 + T2) / 2 - R_z(yaw) p_PF
        opening = |d|

    The palm has no roll or pitch: targets that are not at the same height are reached in
    yaw only (the fingertips close along the horizontal projection of d, centred on the
    midpoint), and vertically aligned targets keep ``reference_yaw``.

    Args:
        X_WO: the object's pose (RigidTransform or 4x4 matrix).
        targets_O: (2, 3) contact targets in O.
        geometry: the hand's :class:`ParallelJawGeometry` (default one if None).

    Returns:
        (pose, opening): pose = array [x, y, z, yaw] [m, rad], opening [m].
    """
    geometry = ParallelJawGeometry() if geometry is None else geometry
    if not isinstance(geometry, ParallelJawGeometry):
        raise GraspInputError(f"geometry must be a ParallelJawGeometry, got {geometry!r}")
    X = _as_transform(X_WO, "X_WO")
    targets = as_finite_array(targets_O, "targets_O", (2, 3))
    T1, T2 = (X.multiply(t) for t in targets)
    d = T1 - T2
    horizontal = math.hypot(d[0], d[1])
    if horizontal < 1e-9:
        yaw = geometry.reference_yaw
    else:
        yaw = math.atan2(d[1], d[0]) - 0.5 * math.pi
        yaw += 2.0 * math.pi * round((geometry.reference_yaw - yaw) / (2.0 * math.pi))
    R_WP = RotationMatrix.MakeZRotation(yaw).matrix()
    p_WP = 0.5 * (T1 + T2) - R_WP @ np.asarray(geometry.p_PF)
    return np.array([*p_WP, yaw]), float(np.linalg.norm(d))


class ResidualGraspController(LeafSystem):
    """Platt's residual grasp controllers (thesis ch. 3) acting through a parallel jaw.

    .. pydrake_system::

        name: ResidualGraspController
        input_ports:
        - object_pose
        output_ports:
        - contact_targets
        - gripper_pose
        - finger_opening
        - converged
        - residuals

    Discrete state: the two contact targets x = (p_1, p_2) on the object's shape model, in
    O (group ``contact_targets``, 6 numbers, projected onto the shape at construction) and
    ``[step_size, converged, force_residual, moment_residual, updates, phase]``. Every
    ``period`` seconds (first at t = ``period``) the update performs ONE step of a
    :class:`~drake_grasp.position.controllers.ContactPositionController` (the descent of
    the unit frictionless force residual 3.1-3.2 and moment residual 3.3-3.4 of
    Algorithms 1-2, combined by the switching rule 3.32-3.33 by default), i.e. roughly
    ``p_i <- project(p_i - lambda grad_i eps)`` on the shape, and stores the new targets, the
    controller's next step size, residuals and phase; once converged it holds.

    The outputs follow the object: ``gripper_pose`` = [x, y, z, yaw] of the palm in W and
    ``finger_opening`` = [|T1 - T2|] from :func:`gripper_command_from_targets` with X_WO
    from ``object_pose`` (abstract RigidTransform), so the palm's pose controller moves
    the fingertips onto the current targets while the object moves. ``converged`` is
    [0] or [1]; ``residuals`` = [eps_f, eps_tau] after the last step (the moment residual
    unscaled, m^2; NaN before the first step). The targets evolve on the shape MODEL
    (thesis 3.5: perfect knowledge of the geometry, no touch sensing): the measured
    contacts are not an input. This keeps the controller deterministic and lets the hand
    lag behind the targets without corrupting them; a touch-based variant (Platt's
    original) would restart from the sensor's positions every step.

    Args:
        shape: the object's shape model (e.g. ``Box``), in O.
        initial_targets: (2, 3) initial contact targets in O.
        period: the update period [s].
        controller, parametrization: passed to ``ContactPositionController``.
        geometry: the hand's :class:`ParallelJawGeometry`.
        **controller_options: further keyword arguments of ``ContactPositionController``
            (``tol``, ``beta``, ...).
    """

    _STEP, _CONVERGED, _FORCE, _MOMENT, _UPDATES, _PHASE = range(6)

    def __init__(
        self,
        shape,
        initial_targets,
        period: float = 0.01,
        controller: str = "switching",
        parametrization: str = "pole_free",
        geometry: ParallelJawGeometry | None = None,
        **controller_options,
    ):
        LeafSystem.__init__(self)
        from drake_grasp.position.controllers import ContactPositionController

        geometry = ParallelJawGeometry() if geometry is None else geometry
        if not isinstance(geometry, ParallelJawGeometry):
            raise GraspInputError(f"geometry must be a ParallelJawGeometry, got {geometry!r}")
        self.geometry = geometry
        period = as_nonnegative_float(period, "period")
        if period <= 0.0:
            raise GraspInputError(f"period must be > 0, got {period!r}")
        self.period = period
        try:
            self._controller = ContactPositionController(
                shape, controller=controller, parametrization=parametrization, **controller_options
            )
        except TypeError as exc:  # an unknown keyword option
            raise GraspInputError(
                f"bad ContactPositionController options {sorted(controller_options)}: {exc}"
            ) from exc
        targets = self._initial_targets(initial_targets, "initial_targets")
        self._targets_index = self.DeclareDiscreteState(targets.reshape(-1))
        self._info_index = self.DeclareDiscreteState(self._initial_info(targets))
        self.DeclarePeriodicDiscreteUpdateEvent(period, period, self.UpdateTargets)

        self._pose_port = self.DeclareAbstractInputPort(
            "object_pose", AbstractValue.Make(RigidTransform())
        )
        self._targets_port = self.DeclareStateOutputPort("contact_targets", self._targets_index)
        self._gripper_pose_port = self.DeclareVectorOutputPort(
            "gripper_pose", 4, self.CalcGripperPose
        )
        self._opening_port = self.DeclareVectorOutputPort(
            "finger_opening", 1, self.CalcFingerOpening
        )
        self._converged_port = self.DeclareVectorOutputPort("converged", 1, self.CalcConverged)
        self._residuals_port = self.DeclareVectorOutputPort("residuals", 2, self.CalcResiduals)

    @property
    def controller(self):
        """The ContactPositionController stepped by the updates."""
        return self._controller

    def _initial_targets(self, targets, name: str) -> np.ndarray:
        targets = as_finite_array(targets, name, (2, 3))
        return np.asarray(self._controller.project(targets), dtype=float).reshape(2, 3)

    def _initial_info(self, targets: np.ndarray) -> np.ndarray:
        step_size = float(self._controller.initial_step_size(targets))
        return np.array([step_size, 0.0, np.nan, np.nan, 0.0, -1.0])

    def get_object_pose_input_port(self):
        return self._pose_port

    def get_contact_targets_output_port(self):
        return self._targets_port

    def get_gripper_pose_output_port(self):
        return self._gripper_pose_port

    def get_finger_opening_output_port(self):
        return self._opening_port

    def get_converged_output_port(self):
        return self._converged_port

    def get_residuals_output_port(self):
        return self._residuals_port

    def targets(self, context) -> np.ndarray:
        """The current contact targets (2, 3) in O."""
        return context.get_discrete_state(self._targets_index).CopyToVector().reshape(2, 3)

    def num_updates(self, context) -> int:
        """How many controller steps have been taken."""
        return int(context.get_discrete_state(self._info_index).GetAtIndex(self._UPDATES))

    def phase(self, context) -> str | None:
        """The phase of the last step (``"force"``, ``"moment"``, ...; None before any)."""
        code = int(context.get_discrete_state(self._info_index).GetAtIndex(self._PHASE))
        return PHASE_NAMES[code] if 0 <= code < len(PHASE_NAMES) else None

    def SetTargets(self, context, targets) -> None:
        """Restart the controller from ``targets`` (2, 3) in O (projected onto the shape;
        step size, residuals and convergence re-initialised)."""
        targets = self._initial_targets(targets, "targets")
        context.SetDiscreteState(self._targets_index, targets.reshape(-1))
        context.SetDiscreteState(self._info_index, self._initial_info(targets))

    def UpdateTargets(self, context, discrete_state):
        info = context.get_discrete_state(self._info_index).CopyToVector()
        if info[self._CONVERGED] > 0.5:
            return
        step = self._controller.step(self.targets(context), float(info[self._STEP]))
        next_step = float(step.next_step_size)
        if not next_step > 0.0:  # no acceptable step: restart the line search next time
            next_step = float(self._controller.initial_step_size())
        info[self._STEP] = next_step
        info[self._CONVERGED] = 1.0 if step.converged else 0.0
        info[self._FORCE] = step.force_residual
        info[self._MOMENT] = step.moment_residual
        info[self._UPDATES] += 1
        info[self._PHASE] = PHASE_NAMES.index(step.phase) if step.phase in PHASE_NAMES else -1
        positions = np.asarray(step.positions, dtype=float).reshape(-1)
        discrete_state.get_mutable_vector(self._targets_index).SetFromVector(positions)
        discrete_state.get_mutable_vector(self._info_index).SetFromVector(info)

    def _command(self, context):
        X_WO = self._pose_port.Eval(context)
        return gripper_command_from_targets(X_WO, self.targets(context), self.geometry)

    def CalcGripperPose(self, context, output):
        output.SetFromVector(self._command(context)[0])

    def CalcFingerOpening(self, context, output):
        output.SetFromVector([self._command(context)[1]])

    def CalcConverged(self, context, output):
        info = context.get_discrete_state(self._info_index).CopyToVector()
        output.SetFromVector([info[self._CONVERGED]])

    def CalcResiduals(self, context, output):
        info = context.get_discrete_state(self._info_index).CopyToVector()
        output.SetFromVector(info[[self._FORCE, self._MOMENT]])
