"""The grasp and its grasp matrix (thesis 2.3.1, equations 2.13-2.22).

``G = G~ B`` maps the stacked contact-frame force components ``f_c`` (2.24) to the wrench
``[force; torque]`` they apply to the object at its centre of mass, expressed in O:

    G~_i = [[R_OC_i,          0     ],
            [hat(p_i) R_OC_i, R_OC_i]]          (2.14), p_i = p_OC_i - p_O,com
    G    = [G~_1 B_1, ..., G~_nc B_nc]          (2.22), B_i the selection matrices (2.19)

so that ``G f_c = sum_i wrench_i`` and equilibrium under an external wrench reads
``G f_c = -w_ext``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drake_grasp._validation import (
    MAX_TORSIONAL_FRICTION,
    as_bounded_float,
    as_finite_array,
    as_friction,
    as_point,
)
from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.contact import Contact, ContactModel, selection_matrix

_FRICTIONLESS = ContactModel.FRICTIONLESS
_SOFT_FINGER = ContactModel.SOFT_FINGER


def hat(vector) -> np.ndarray:
    """The skew-symmetric matrix with ``hat(a) @ b == cross(a, b)`` (2.13)."""
    x, y, z = np.asarray(vector, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def grasp_matrix_from_partials(grasp: Grasp) -> np.ndarray:
    """G = [G~_1 B_1, ..., G~_nc B_nc] (2.22) as the literal product of (2.14) and (2.19).

    The reference definition; :meth:`Grasp.grasp_matrix` computes the same matrix faster.
    """
    return np.hstack(
        [
            partial_grasp_matrix(contact, grasp.center_of_mass) @ selection_matrix(contact.model)
            for contact in grasp.contacts
        ]
    )


def partial_grasp_matrix(contact: Contact, center_of_mass=(0.0, 0.0, 0.0)) -> np.ndarray:
    """G~_i in R^{6x6} (2.14) for one contact, about the centre of mass."""
    rotation = contact.rotation
    p = contact.position - np.asarray(center_of_mass, dtype=float)
    matrix = np.zeros((6, 6))
    matrix[:3, :3] = rotation
    matrix[3:, :3] = hat(p) @ rotation
    matrix[3:, 3:] = rotation
    return matrix


@dataclass(frozen=True, eq=False)
class Grasp:
    """A set of contacts on one object with its friction parameters.

    Args:
        contacts: the contacts (any number >= 1, any mix of models).
        friction: Coulomb coefficient 0 <= mu <= 1e6 (2.2).
        torsional_friction: 0 <= gamma <= 1e9 of the soft-finger bound |tau_n| <= gamma f_n
            (2.4), a length [m] as in the thesis (gamma = 0.2 there).
        center_of_mass: p_O,com, the point about which torques are taken (default the origin
            of O).
    """

    contacts: tuple[Contact, ...]
    friction: float
    torsional_friction: float = 0.0
    center_of_mass: np.ndarray = (0.0, 0.0, 0.0)  # stored as an ndarray by __post_init__

    def __post_init__(self):
        contacts = tuple(self.contacts) if isinstance(self.contacts, Sequence) else None
        if contacts is None:
            raise GraspInputError(f"contacts must be a sequence of Contact, got {self.contacts!r}")
        if not contacts:
            raise GraspInputError("a grasp needs at least one contact, got none")
        for index, contact in enumerate(contacts):
            if not isinstance(contact, Contact):
                raise GraspInputError(f"contacts[{index}] must be a Contact, got {contact!r}")
        object.__setattr__(self, "contacts", contacts)
        object.__setattr__(self, "_models", tuple(contact.model for contact in contacts))
        object.__setattr__(self, "friction", as_friction(self.friction, positive=False))
        object.__setattr__(
            self,
            "torsional_friction",
            as_bounded_float(self.torsional_friction, "torsional_friction", MAX_TORSIONAL_FRICTION),
        )
        object.__setattr__(self, "center_of_mass", as_point(self.center_of_mass, "center_of_mass"))

    @property
    def num_contacts(self) -> int:
        return len(self.contacts)

    @property
    def num_components(self) -> int:
        """l, the total number of transmitted wrench components (2.21)."""
        return sum(contact.num_components for contact in self.contacts)

    @property
    def component_slices(self) -> list[slice]:
        """The slice of f_c belonging to each contact."""
        slices, start = [], 0
        for contact in self.contacts:
            slices.append(slice(start, start + contact.num_components))
            start += contact.num_components
        return slices

    @property
    def models(self) -> tuple[ContactModel, ...]:
        """The contact models, one per contact (computed once at construction)."""
        return self._models

    @property
    def positions(self) -> np.ndarray:
        return np.array([contact.position for contact in self.contacts])

    @property
    def normals(self) -> np.ndarray:
        return np.array([contact.normal for contact in self.contacts])

    def grasp_matrix(self) -> np.ndarray:
        """G = G~ B in R^{6 x l} (2.22), assembled column-wise.

        For contact i with R_OC_i = [c_x, c_y, c_z] (c_x = -n) and p_i = p_OC_i - p_com the
        columns are ``[c_k; p_i x c_k]`` for the force components k = x, y, z and ``[0; c_x]``
        for the soft-finger torsion: exactly the columns of G~_i (2.14) that B_i (2.19)
        keeps (:func:`grasp_matrix_from_partials` is the literal product; the tests check that
        both agree). Written with Python floats it is about 5x faster than the 6x6 products
        for a few contacts (numpy's per-call overhead dominates at this size), which matters
        at controller rates.
        """
        cx, cy, cz = self.center_of_mass.tolist()
        columns: list[float] = []  # G column by column, six entries each
        for contact in self.contacts:
            (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = contact._rotation.tolist()
            x, y, z = contact.position.tolist()
            x -= cx
            y -= cy
            z -= cz
            model = contact.model
            columns += (a0, b0, c0, y * c0 - z * b0, z * a0 - x * c0, x * b0 - y * a0)
            if model is _FRICTIONLESS:
                continue
            columns += (a1, b1, c1, y * c1 - z * b1, z * a1 - x * c1, x * b1 - y * a1)
            columns += (a2, b2, c2, y * c2 - z * b2, z * a2 - x * c2, x * b2 - y * a2)
            if model is _SOFT_FINGER:
                columns += (0.0, 0.0, 0.0, a0, b0, c0)
        # One flat list -> one array, transposed to a C-ordered 6 x l copy (cheaper than
        # numpy parsing six nested row lists).
        return np.ascontiguousarray(np.array(columns, dtype=float).reshape(-1, 6).T)

    def split_forces(self, stacked) -> list[np.ndarray]:
        """Split a stacked f_c (2.24) into one component array per contact."""
        f = as_finite_array(stacked, "stacked forces", (self.num_components,))
        return [f[s].copy() for s in self.component_slices]

    @classmethod
    def from_arrays(
        cls,
        positions,
        normals,
        friction: float,
        torsional_friction: float = 0.0,
        model: ContactModel = ContactModel.SOFT_FINGER,
        center_of_mass=(0.0, 0.0, 0.0),
    ) -> Grasp:
        """Build a grasp from (n, 3) arrays of positions and outward normals."""
        p = as_finite_array(positions, "positions", (None, 3))
        n = as_finite_array(normals, "normals", (None, 3))
        if len(p) != len(n):
            raise GraspInputError(
                f"positions and normals must have the same length, got {len(p)} and {len(n)}"
            )
        contacts = []
        for index, (pi, ni) in enumerate(zip(p, n)):
            try:
                contacts.append(Contact(pi, ni, model))
            except GraspInputError as exc:
                raise GraspInputError(f"contact {index} (normals[{index}]): {exc}") from exc
        return cls(contacts, friction, torsional_friction, center_of_mass)
