"""The object description: THE one place an object's shape, mass, friction, model and rest pose
come from.

:func:`load_object` returns a :class:`GraspObject`; everything downstream takes its facts from
it: the position controllers its ``shape``, the force optimiser its ``friction``,
``torsional_friction`` and weight (:meth:`GraspObject.weight_wrench`), the simulation its
``model_url`` (with the mass and the contact friction of object AND fingers set to the
description's values, see :mod:`drake_grasp.sim.scene`), the reports its name and numbers.

Mass and friction are read from the model file once (SDF ``<mass>``, ``drake:mu_dynamic`` /
``drake:mu_static``); the keyword overrides of :func:`load_object` replace them everywhere.
The torsional friction gamma (soft-finger model, thesis 2.4, a length [m]) is not a property
of Drake's contact model; it is the registered object's value (the thesis' 0.2 m for both
shipped objects) unless overridden.

Sources:

* the registered names ``"cube"`` (the thesis cube, edge 0.05 m, 2.0 kg, mu 0.33) and
  ``"hexagonal_prism"`` (Fig. 6.1, 1.0 kg, mu 0.33);
* an SDF or URDF file or a ``package://`` URL of one (e.g. Drake's YCB objects,
  ``package://drake_models/ycb/006_mustard_bottle.sdf``): mass, centre of mass and friction
  from the file (mu :data:`DEFAULT_FRICTION` when it declares none, ``friction_source`` says
  so), the shape from its visual mesh (the real surface; the collision proxy otherwise), the
  simulation loads the file itself (its own collision geometry);
* a mesh file (OBJ, STL, PLY, glTF/GLB): needs ``mass`` (or ``density``); O is the mesh frame
  shifted to its centre of mass; inertia from the mesh when it is watertight, else from its
  convex hull (``mass_properties_from``); the simulation gets a generated SDF whose visual is
  the mesh and whose collision geometry is its convex hull or, for a non-convex mesh, a convex
  decomposition (CoACD; ``collision_from``, :mod:`drake_grasp.geometry.decomposition`), point
  contact.

Rest pose of a file's object (the registered ones carry their own): on a face of its bounding
box, the lowest that stands at least 4 cm tall among those whose thinner horizontal side fits
the default hand's opening (the parallel jaw opens 8 cm), that side along the closing axis of
the default grasp (:func:`drake_grasp.object_files.standing_rest_pose`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from drake_grasp._validation import MAX_PATH_LENGTH, as_positive_float, short
from drake_grasp.errors import GraspInputError
from drake_grasp.grasp_object import (
    MESH_SUFFIXES,
    GraspObject,
)


@dataclass(frozen=True)
class _Registered:
    """A shipped object: its model, the shape matching the model's collision geometry, the
    pose in which it rests on the table top, gamma and the default closing yaw."""

    model_url: str
    body_name: str
    shape: Callable
    rest_pose: tuple[float, float, float, float, float, float]
    torsional_friction: float
    grasp_yaw: float


def _cube_shape():
    from drake_grasp.geometry.box import Box

    return Box(0.05)


def _prism_shape():
    from drake_grasp.geometry.polyhedron import ConvexPolyhedron

    return ConvexPolyhedron.hexagonal_prism()


#: The registered objects (models/README_*.md gives each model's geometry and why). Rest poses
#: put the object on the table top z = 0: the cube's 1 mm corner spheres stand 0.5 mm proud of
#: its faces; the prism stands on an end cap (O's y axis vertical, roll 90 degrees). The default
#: closing yaw closes the cube along O's y and the standing prism across its vertical faces.
REGISTERED = {
    "cube": _Registered(
        "package://drake_grasp/cube.sdf", "cube", _cube_shape, (0, 0, 0.0255, 0, 0, 0), 0.2, 0.0
    ),
    "hexagonal_prism": _Registered(
        "package://drake_grasp/hexagonal_prism.sdf",
        "hexagonal_prism",
        _prism_shape,
        (0, 0, 0.0505, math.pi / 2, 0, 0),
        0.2,
        math.pi / 2,
    ),
}


def load_object(
    source,
    *,
    mass: float | None = None,
    friction: float | None = None,
    torsional_friction: float | None = None,
    scale: float = 1.0,
    density: float | None = None,
    collision: str = "auto",
) -> GraspObject:
    """The :class:`GraspObject` named by ``source``, with optional overrides.

    ``source``: a registered name (:data:`REGISTERED`), an SDF or URDF file or ``package://`` URL, a
    mesh file (module docstring) or a GraspObject (returned with the overrides applied). Mass
    and friction come from the model file; ``mass``, ``friction`` and ``torsional_friction``
    override them for everything downstream. ``scale`` multiplies a mesh file's coordinates
    (for files not in metres); ``density`` [kg/m^3] gives a bare mesh its mass; ``collision``
    ("auto", "hull" or "decomposition") how a bare mesh collides in the simulation
    (:mod:`drake_grasp.geometry.decomposition`; the result's ``collision_from`` says which).
    """
    if isinstance(source, GraspObject):
        base = source
    elif isinstance(source, str | Path):
        if len(str(source)) > MAX_PATH_LENGTH:
            raise GraspInputError(
                f"object path or URL of {len(str(source))} characters (at most "
                f"{MAX_PATH_LENGTH}): {short(source)!r}"
            )
        scale = as_positive_float(scale, "scale")
        if density is not None:
            density = as_positive_float(density, "density")
        # A bare mesh needs its mass (or density) to build its model; others take it after.
        needs_mass = Path(str(source)).suffix.lower() in MESH_SUFFIXES
        base = _load_source(
            str(source), scale, mass if needs_mass else None, density, str(collision)
        )
    else:
        raise GraspInputError(f"unknown object {source!r}: give a name, a file or a URL")
    return base.with_overrides(mass=mass, friction=friction, torsional_friction=torsional_friction)


@lru_cache(maxsize=32)
def _load_source(
    text: str, scale: float, mass: float | None, density: float | None, collision: str = "auto"
):
    """The description of a registered name or file, built once per process (a mesh's
    spatial index and a generated model are not rebuilt for every trial)."""
    if text in REGISTERED:
        if scale != 1.0:
            raise GraspInputError(f"scale applies to mesh files, not to {text!r}")
        return _load_registered(text)
    if not _looks_like_file(text):
        raise GraspInputError(
            f"unknown object {text!r}; registered objects are {sorted(REGISTERED)}, or give "
            "an SDF, URDF or mesh file or a package:// URL"
        )
    from drake_grasp.object_files import load_mesh_object, load_model_object

    suffix = Path(text).suffix.lower()
    if suffix in MESH_SUFFIXES:
        return load_mesh_object(text, mass=mass, density=density, scale=scale, collision=collision)
    if suffix in (".sdf", ".urdf"):
        if scale != 1.0:
            raise GraspInputError(f"scale applies to mesh files, not to {text!r}")
        return load_model_object(text)
    raise GraspInputError(
        f"{text!r}: unknown object file type {suffix!r}; expected .sdf, .urdf or a mesh "
        f"({', '.join(MESH_SUFFIXES)})"
    )


def _looks_like_file(text: str) -> bool:
    return text.startswith(("package://", "file://")) or Path(text).suffix != ""


def _load_registered(name: str) -> GraspObject:
    from drake_grasp.model_files import link_friction, read_sdf

    entry = REGISTERED[name]
    facts = read_sdf(entry.model_url)
    link = facts.link(entry.body_name)
    if link.mass is None:
        raise GraspInputError(f"{entry.model_url}: link {entry.body_name!r} has no <mass>")
    return GraspObject(
        name=name,
        shape=entry.shape(),
        mass=link.mass,
        center_of_mass=link.center_of_mass,
        friction=link_friction(facts, entry.body_name),
        torsional_friction=entry.torsional_friction,
        model_url=entry.model_url,
        body_name=entry.body_name,
        rest_pose=entry.rest_pose,
        grasp_yaw=entry.grasp_yaw,
    )
