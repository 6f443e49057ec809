"""Unit residuals of measured contacts and the centring of a UFE grasp on the centre of mass."""

from __future__ import annotations

import numpy as np

from drake_grasp.geometry.normal_cones import surface_normals
from drake_grasp.mechanics import residuals


def unit_residuals(positions, normals) -> tuple[float, float]:
    """(eps_f, eps_tau) of (3.1)-(3.4) for the given (measured) contacts, from
    :mod:`drake_grasp.mechanics.residuals`: eps_f = 0.5 |sum_i n_i|^2 and
    eps_tau = 0.5 |sum_i (p_i - c) x n_i|^2, c the contacts' centroid (the thesis' "contact
    centroid reference frame"). Measured normals are renormalised first."""
    n = np.asarray(normals, dtype=float)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    return float(residuals.force_residual(n)), float(residuals.moment_residual(positions, n))


def axis_offset(positions, center_of_mass=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The vector from the centre of mass to the nearest point of the line through two contacts
    (the grasp axis), perpendicular to it [m]."""
    p = np.asarray(positions, dtype=float)
    axis = p[0] - p[1]
    axis = axis / np.linalg.norm(axis)
    d = 0.5 * (p[0] + p[1]) - np.asarray(center_of_mass, dtype=float)
    return d - float(d @ axis) * axis


def centre_on_com(
    shape,
    positions,
    normals,
    tol: float = 1e-12,
    center_of_mass=(0.0, 0.0, 0.0),
    angle_tol_deg: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Slide a two-finger UFE grasp across its faces so its axis passes through the COM.

    An EXTENSION of the thesis, not in it. The moment residual (3.3)-(3.4) is taken about the
    contacts' centroid, so unit frictionless equilibrium says nothing about where the grasp
    axis passes relative to the centre of mass: a UFE grasp 8 mm off the COM is as good as a
    centred one for the thesis' controllers and for the force optimiser, whose soft-finger
    model (4.22) lets each finger resist the weight's moment about the axis by torsion up to
    gamma f_n = 0.2 m x f_n. Real pads cannot (the simulated 2x2-sphere pad's torsional
    capacity is about mu x 11 mm, and it shares its friction between torsion and the
    tangential force), so such grasps slip at the optimiser's force. The step: with
    a = (p_0 - p_1)/|p_0 - p_1| and d = (p_0 + p_1)/2 - p_com, move both contacts by
    -(d - (d.a) a) (:func:`axis_offset`) and project them on the surface (their normals
    those a simulation sees: on a mesh the faces', :func:`surface_normals`). Accepted when both
    contacts keep their normals (same faces) and the unit residuals stay <= ``tol``, or, with
    ``angle_tol_deg`` > 0, when each normal turned by at most that angle and the two stay
    antipodal within it: on a tessellated or scanned surface UFE points are isolated (the
    normals are never exactly antipodal elsewhere), and a few degrees are far inside any
    friction cone (mu = 0.5: 26.6 degrees), so the centred grasp holds with less force.
    Otherwise the grasp is returned unchanged. Returns (positions, normals, accepted).
    """
    p = np.asarray(positions, dtype=float)
    n = np.asarray(normals, dtype=float)
    if p.shape != (2, 3) or float(np.linalg.norm(p[0] - p[1])) < 1e-12:
        return p, n, False
    moved = np.asarray(shape.project(p - axis_offset(p, center_of_mass)), dtype=float)
    moved_normals = surface_normals(shape, moved)
    same_faces = np.allclose(moved_normals, n, atol=1e-9)
    eps_f, eps_tau = unit_residuals(moved, moved_normals)
    if same_faces and eps_f <= tol and eps_tau <= tol:
        return moved, moved_normals, True
    if angle_tol_deg > 0.0:
        cos_tol = np.cos(np.radians(angle_tol_deg))
        turned = np.sum(moved_normals * n, axis=1) / np.linalg.norm(moved_normals, axis=1)
        antipodal = -float(moved_normals[0] @ moved_normals[1]) / float(
            np.linalg.norm(moved_normals[0]) * np.linalg.norm(moved_normals[1])
        )
        if np.all(turned >= cos_tol) and antipodal >= cos_tol:
            return moved, moved_normals, True
    return p, n, False
