"""Contact models, contacts and their frames (thesis 2.1, 2.3.1, Fig. 2.3).

Conventions (GUIDE section 2):

* ``position`` p_OC is the contact point in the object frame O.
* ``normal`` is the object's OUTWARD unit surface normal n at the contact; the finger pushes
  along ``-n``. A non-unit normal is normalised; a zero-length one is an error.
* The contact frame C has its x axis along ``-n`` (into the object, the direction of a
  compressive normal force, as the thesis' 4.1.3 and Fig. 4.1 "x-axis pointing in negative
  contact normal direction"), and two tangents t1, t2 with ``x = t1 x t2`` (right-handed).
  Contact-force components are therefore ordered normal first:
  ``[f_n, f_t1, f_t2]`` (point with friction), ``[f_n, f_t1, f_t2, tau_n]`` (soft finger),
  ``[f_n]`` (frictionless), with ``f_n >= 0`` compressive, and the force on the object is
  ``f_n (-n) + f_t1 t1 + f_t2 t2``; ``tau_n`` is the torque about the x axis (-n).
* The thesis (Fig. 2.3) writes the selection matrices with the normal along z; with the
  normal first the same matrices select components 1, 1..3 and 1..4 of the contact wrench
  ``[f_x, f_y, f_z, tau_x, tau_y, tau_z]``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from drake_grasp._validation import as_finite_array, as_point, as_unit_vector
from drake_grasp.errors import GraspInputError


class ContactModel(enum.Enum):
    """The three static contact models of thesis 2.1."""

    FRICTIONLESS = "frictionless"
    POINT_WITH_FRICTION = "point_with_friction"
    SOFT_FINGER = "soft_finger"

    @property
    def num_components(self) -> int:
        """l_i, the number of wrench components the contact transmits."""
        return _NUM_COMPONENTS[self]


_NUM_COMPONENTS = {
    ContactModel.FRICTIONLESS: 1,
    ContactModel.POINT_WITH_FRICTION: 3,
    ContactModel.SOFT_FINGER: 4,
}


def selection_matrix(model: ContactModel) -> np.ndarray:
    """B_i in R^{6 x l_i} (2.19, Fig. 2.3) with the normal as the contact frame's x axis."""
    model = _as_model(model)
    columns = {
        ContactModel.FRICTIONLESS: [0],
        ContactModel.POINT_WITH_FRICTION: [0, 1, 2],
        ContactModel.SOFT_FINGER: [0, 1, 2, 3],
    }[model]
    return np.eye(6)[:, columns]


def default_tangent(normal: np.ndarray) -> np.ndarray:
    """A unit vector orthogonal to ``normal``, chosen deterministically and continuously
    except where the helper axis switches (the axis least aligned with the normal)."""
    helper = np.zeros(3)
    helper[int(np.argmin(np.abs(normal)))] = 1.0
    tangent = helper - normal * float(normal @ helper)
    return tangent / np.linalg.norm(tangent)


def contact_rotation(normal: np.ndarray, tangent: np.ndarray | None = None) -> np.ndarray:
    """R_OC: columns are the contact frame's axes [-n, t1, t2] expressed in O.

    ``tangent`` (optional) fixes t1; its component along n is removed.
    """
    n = as_unit_vector(normal, "normal")
    if tangent is None:
        t1 = default_tangent(n)
    else:
        t = as_finite_array(tangent, "tangent", shape=(3,))
        scale = float(np.abs(t).max())
        if scale == 0.0:
            raise GraspInputError(f"tangent must have non-zero length, got {tangent!r}")
        t = t / scale  # before squaring: 1e200 or 1e-200 tangents normalise to full precision
        t = t - n * float(n @ t)
        norm = float(np.linalg.norm(t))
        if norm < 1e-9:
            raise GraspInputError(f"tangent must not be parallel to the normal, got {tangent!r}")
        t1 = t / norm
    x = -n
    t2 = np.cross(x, t1)
    return np.column_stack([x, t1, t2])


def _as_model(model) -> ContactModel:
    if isinstance(model, ContactModel):
        return model
    try:
        return ContactModel(model)
    except ValueError as exc:
        raise GraspInputError(
            f"unknown contact model {model!r}; expected one of {[m.value for m in ContactModel]}"
        ) from exc


@dataclass(frozen=True, eq=False)
class Contact:
    """One finger contact on the object.

    Args:
        position: p_OC, the contact point in the object frame [m].
        normal: the object's outward surface normal at the contact (normalised here).
        model: the contact model (default soft finger).
        tangent: optional first tangent t1 of the contact frame; by default one is derived
            from the normal (:func:`default_tangent`). Exact-cone results and quality metrics
            do not depend on it; linearised-pyramid results do (the pyramid is not
            rotation-invariant about the normal).
    """

    position: np.ndarray
    normal: np.ndarray
    model: ContactModel = ContactModel.SOFT_FINGER
    tangent: np.ndarray | None = field(default=None)

    def __post_init__(self):
        object.__setattr__(self, "position", as_point(self.position, "position"))
        object.__setattr__(self, "normal", as_unit_vector(self.normal, "normal"))
        object.__setattr__(self, "model", _as_model(self.model))
        rotation = contact_rotation(self.normal, self.tangent)
        object.__setattr__(self, "tangent", rotation[:, 1].copy())
        object.__setattr__(self, "_rotation", rotation)

    @property
    def rotation(self) -> np.ndarray:
        """R_OC, columns [-n, t1, t2] (see the module docstring)."""
        return self._rotation

    @property
    def num_components(self) -> int:
        return self.model.num_components

    def wrench(self, force_components, center_of_mass=(0.0, 0.0, 0.0)) -> np.ndarray:
        """The wrench [force; torque] on the object at the centre of mass, in O, that this
        contact applies with the given contact-frame components (2.11, 2.18)."""
        f = as_finite_array(force_components, "force_components", (self.num_components,))
        com = as_point(center_of_mass, "center_of_mass")
        full = np.zeros(6)
        full[: self.num_components] = f
        with np.errstate(over="ignore", invalid="ignore"):  # checked below
            force = self.rotation @ full[:3]
            torque = np.cross(self.position - com, force)
            torque = torque + self.rotation @ full[3:]
            wrench = np.concatenate([force, torque])
        if not np.isfinite(wrench).all():
            raise GraspInputError(
                f"the wrench of force_components {force_components!r} overflows float64"
            )
        return wrench
