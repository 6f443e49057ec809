"""What a fingertip hand's trial plans before it simulates: the contacts, the stand-in pinch and
the fingertip forces (docs/allegro.md). Plain numbers; no Drake systems.

Forces. ``"optimized"`` (:func:`optimized_forces`): the force optimiser (point contact with
friction, exact Lorentz cones, objective "l2" by default) for the object's weight wrench
``G f = -w``, planned with the friction reduced to mu / (1 + margin) so the command lies
strictly inside the true cones (the optimum with mu itself lies on their boundary).
``"squeeze"`` (:func:`squeeze_forces`): normal forces only, in the internal-force pattern of a
thumb against the other fingers, scaled so that the largest is the squeeze; the weight is then
carried by the friction the fingertip impedance calls up.
"""

from __future__ import annotations

import numpy as np

from drake_grasp._validation import as_finite_array, as_nonnegative_float, as_positive_float
from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.contact import Contact, ContactModel
from drake_grasp.mechanics.grasp import Grasp


def fingertip_contacts(grasp_object, positions, normals=None) -> list[Contact]:
    """Point-with-friction contacts at ``positions`` (n x 3 in O), normals from the shape if
    not given."""
    p = as_finite_array(positions, "contact_targets")
    if p.ndim != 2 or p.shape[1] != 3:
        raise GraspInputError(f"contact_targets must be n x 3, got shape {p.shape}")
    n = grasp_object.shape.normal(p) if normals is None else normals
    n = as_finite_array(n, "contact_normals", p.shape)
    return [Contact(pi, ni, ContactModel.POINT_WITH_FRICTION) for pi, ni in zip(p, n)]


def pinch_targets(
    grasp_object, spread: float = 0.012, angles: int = 12, offset_O=(0.0, 0.0, 0.0), yaw=0.0
) -> np.ndarray:
    """A stand-in three-contact pinch (3 x 3 in O, thumb first): the horizontal direction d
    (in W at rest) across which the object is thinnest through its centre of mass (``angles``
    candidates over 180 degrees, the first of equals from d = -y_W), turned by ``yaw`` [rad]
    about W's z; the pinch centre c = the centre of mass + ``offset_O``; the thumb where the
    ray from c along d leaves the object, the two fingers where the rays from c +- ``spread``
    along the horizontal a = z_W x d leave along -d (the virtual finger's split,
    :func:`~drake_grasp.position.virtual_finger.split_virtual_finger`)."""
    from drake_grasp.geometry.rays import exit_distance
    from drake_grasp.geometry.transforms import rotation_z
    from drake_grasp.position.virtual_finger import split_virtual_finger

    shape, com = grasp_object.shape, np.asarray(grasp_object.center_of_mass, dtype=float)
    R_OW = grasp_object.rest_rotation.T
    best = None
    for k in range(angles):
        phi = -0.5 * np.pi + np.pi * k / angles
        d_W = rotation_z(phi)[:, 0]
        width = exit_distance(shape, com, R_OW @ d_W) + exit_distance(shape, com, -R_OW @ d_W)
        if best is None or width < best[0] - 1e-9:
            best = (width, phi)
    phi = best[1] + float(yaw)
    d = R_OW @ rotation_z(phi)[:, 0]
    centre = com + as_finite_array(offset_O, "offset_O", (3,))
    thumb = centre + exit_distance(shape, centre, d) * d
    virtual = centre + exit_distance(shape, centre, -d) * -d
    spread = as_positive_float(spread, "spread")
    fingers = split_virtual_finger(shape, thumb, virtual, R_OW[:, 2], spread)
    return np.array([thumb, *fingers])


def optimized_forces(
    grasp_object, contacts, margin: float = 0.15, objective: str = "l2"
) -> np.ndarray:
    """Per-contact components [f_n, f_t1, f_t2] (n x 3) for the weight wrench, planned with
    mu / (1 + margin) (module docstring), minimising ``objective`` (the force optimiser's).
    Raises InfeasibleGraspError if none exist."""
    from drake_grasp.force.optimizer import optimize_grasp_forces

    mu = grasp_object.friction / (1.0 + as_nonnegative_float(margin, "margin"))
    grasp = Grasp(contacts, mu, center_of_mass=grasp_object.center_of_mass)
    solution = optimize_grasp_forces(grasp, grasp_object.weight_wrench(), objective=objective)
    return np.array([np.asarray(f, dtype=float) for f in solution.forces])


def squeeze_forces(contacts, squeeze_force: float) -> np.ndarray:
    """Normal-only components (n x 3) of the initial squeeze, for a thumb (contact 0) opposed
    by the other fingers: equal finger forces lambda_f, the thumb's lambda_t balancing them
    along the grip axis u (thumb contact to the fingers' centroid),
    lambda_t |n_0 . u| = lambda_f sum_i |n_i . u| (for a thumb against two fingers on parallel
    faces the exact internal force (1, 1/2, 1/2)); scaled so that the largest force is
    ``squeeze_force``. GraspInputError unless every normal has a component along u."""
    p = np.array([c.position for c in contacts])
    normals = np.array([c.normal for c in contacts])
    if len(contacts) < 2:
        raise GraspInputError(f"a squeeze needs at least two contacts, got {len(contacts)}")
    u = p[1:].mean(axis=0) - p[0]
    u /= max(np.linalg.norm(u), 1e-300)
    along = np.abs(normals @ u)
    if np.any(along < 0.1):
        raise GraspInputError(f"the contact normals do not oppose along the grip axis: {along}")
    pattern = np.ones(len(contacts))
    pattern[0] = along[1:].sum() / along[0]
    f_n = as_positive_float(squeeze_force, "squeeze_force") * pattern / pattern.max()
    return np.column_stack([f_n, np.zeros((len(contacts), 2))])


__all__ = ["fingertip_contacts", "optimized_forces", "pinch_targets", "squeeze_forces"]
