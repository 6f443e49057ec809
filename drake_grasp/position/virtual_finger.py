"""Position optimisation of a thumb-and-two-finger pinch through a virtual finger.

With unit normals the thesis' force residual (3.1) of a thumb opposed by two fingers on the
opposite face is |-d + 2 d|^2 / 2 = 1/2, never zero: three contacts on a box admit no unit
frictionless equilibrium, and the controllers can only lift a finger. A hand that pinches
with its thumb against two fingers uses the two as one *virtual finger* (Arbib, Iberall and
Lyons 1985): :func:`pinch_candidates` runs the two-contact controllers (3.4) on the thumb and
the virtual finger (the fingers' mean contact, on the surface), slides that pair onto the
centre of mass (:func:`~drake_grasp.position.centring.centre_on_com`), then splits the
virtual finger again: the two fingers leave the object along -d from c +- s a, with d the
grasp axis (virtual finger to thumb), c the pair's midpoint, a the horizontal perpendicular
to d (z_W x d in O at rest) and s the fingers' half spacing. The split keeps the moment of the
normals about the axis at zero by symmetry, so the force optimiser then finds the thumb's
force twice each finger's on parallel faces (docs/allegro.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.rays import exit_distance
from drake_grasp.position.centring import centre_on_com


@dataclass
class PinchCandidates:
    """The two-contact solution (``pair``: a
    :class:`~drake_grasp.position.solution.PositionSolution`) and the thumb-first pinches
    (3, 3) with their outward normals built from it: ``{"ufe": (positions, normals),
    "centred": ...}`` (``centred`` when the pair could be slid onto the centre of mass)."""

    pair: object
    pinches: dict


def split_virtual_finger(shape, thumb, virtual, up_O, spread: float) -> np.ndarray:
    """The two finger contacts of a virtual finger at ``virtual`` opposite ``thumb``
    (module docstring); ``up_O`` is W's z in O, ``spread`` the half spacing s [m]."""
    thumb, virtual = np.asarray(thumb, float), np.asarray(virtual, float)
    d = thumb - virtual
    if not np.linalg.norm(d) > 1e-9:
        raise GraspInputError("the thumb and the virtual finger coincide")
    d /= np.linalg.norm(d)
    a = np.cross(np.asarray(up_O, float), d)
    if np.linalg.norm(a) < 1e-6:  # a vertical grasp axis: any horizontal perpendicular
        a = np.cross([1.0, 0.0, 0.0], d) if abs(d[0]) < 0.9 else np.cross([0.0, 1.0, 0.0], d)
    a /= np.linalg.norm(a)
    centre = 0.5 * (thumb + virtual)
    starts = [centre - spread * a, centre + spread * a]
    return np.array([c + exit_distance(shape, c, -d) * -d for c in starts])


def pinch_candidates(
    shape,
    positions,
    *,
    up_O,
    spread: float,
    center_of_mass=(0.0, 0.0, 0.0),
    angle_tol_deg: float = 0.0,
    controller: str = "switching",
    **options,
) -> PinchCandidates:
    """Optimise a thumb-first three-contact pinch ``positions`` (3, 3) on ``shape`` through its
    virtual finger (module docstring): the UFE pinch and, when the pair slides onto the centre
    of mass with normals turning by at most ``angle_tol_deg``, the centred one. A pinch whose
    split leaves the object (a pair at the end of a can) is left out. ``options`` go to the
    position controller."""
    from drake_grasp.position.optimize import optimize_contact_positions

    p = np.asarray(positions, dtype=float)
    if p.shape != (3, 3):
        raise GraspInputError(f"a pinch has 3 contacts (thumb first), got shape {p.shape}")
    virtual = shape.project(p[1:].mean(axis=0)[None])[0]
    pair = optimize_contact_positions(
        shape, np.array([p[0], virtual]), controller=controller, **options
    )
    two, normals2 = np.asarray(pair.positions), np.asarray(pair.normals)
    pairs = {"ufe": two}
    moved, _, centred = centre_on_com(
        shape, two, normals2, center_of_mass=center_of_mass, angle_tol_deg=angle_tol_deg
    )
    if centred:
        pairs = {"centred": moved, **pairs}
    pinches = {}
    for name, (thumb, finger) in pairs.items():
        try:
            fingers = split_virtual_finger(shape, thumb, finger, up_O, spread)
        except GraspInputError:
            continue
        out = np.vstack([thumb[None], fingers])
        pinches[name] = (out, np.asarray(shape.normal(out)))
    return PinchCandidates(pair, pinches)


__all__ = ["PinchCandidates", "pinch_candidates", "split_virtual_finger"]
