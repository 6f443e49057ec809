"""Contact sensing: the plant's ContactResults as one FingerContact per finger, in frame O.

:class:`FingerContactSensor` (a LeafSystem) turns the plant's ``ContactResults`` into one
:class:`FingerContact` per finger, expressed in the object frame O (the frame every other
module of drake_grasp works in); :func:`summarize_finger_contacts` is the maths, testable
without a diagram.

Frames (monogram notation): W world, O object (origin at the centre of mass), C contact.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.multibody.tree import RigidBody
from pydrake.systems.framework import LeafSystem

from drake_grasp._validation import as_nonnegative_float
from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.contact import Contact, ContactModel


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
