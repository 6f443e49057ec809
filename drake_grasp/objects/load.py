"""load_object: the one entry point from any object source to a :class:`GraspObject`.

A source is a registered name (:mod:`drake_grasp.objects.registry`), an SDF or URDF file or a
``package://`` URL of one (:mod:`drake_grasp.objects.from_model`), a mesh file
(:mod:`drake_grasp.objects.from_mesh`) or a GraspObject; the :mod:`drake_grasp.objects`
docstring says where each fact comes from.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from drake_grasp._validation import MAX_PATH_LENGTH, as_positive_float, short
from drake_grasp.errors import GraspInputError
from drake_grasp.objects.description import MESH_SUFFIXES, GraspObject
from drake_grasp.objects.registry import REGISTERED, load_registered
from drake_grasp.objects.rest_pose import hand_opening


def load_object(
    source,
    *,
    hand=None,
    rest_opening: float | None = None,
    mass: float | None = None,
    friction: float | None = None,
    torsional_friction: float | None = None,
    scale: float = 1.0,
    density: float | None = None,
    collision: str = "auto",
) -> GraspObject:
    """The :class:`GraspObject` named by ``source``, with optional overrides.

    ``source``: a registered name (:data:`~drake_grasp.objects.registry.REGISTERED`), an SDF or
    URDF file or ``package://`` URL, a mesh file (module docstring) or a GraspObject (returned
    with the overrides applied). ``hand``: the hand description whose opening a file's object
    must fit across at rest (:func:`~drake_grasp.objects.rest_pose.hand_opening`); None: the rest
    pose is not limited by an opening (the registered objects carry their own rest poses).
    ``rest_opening``: that opening [m] itself, instead of ``hand`` (give one of them).
    Mass and friction come from the model file; ``mass``, ``friction`` and
    ``torsional_friction`` override them for everything downstream. ``scale`` multiplies a mesh
    file's coordinates (for files not in metres); ``density`` [kg/m^3] gives a bare mesh its
    mass; ``collision`` ("auto", "hull" or "decomposition") how a bare mesh collides in the
    simulation (:mod:`drake_grasp.geometry.decomposition`; the result's ``collision_from`` says
    which).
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
            str(source),
            scale,
            mass if needs_mass else None,
            density,
            str(collision),
            hand_opening(hand) if rest_opening is None else _rest_opening(rest_opening, hand),
        )
    else:
        raise GraspInputError(f"unknown object {source!r}: give a name, a file or a URL")
    return base.with_overrides(mass=mass, friction=friction, torsional_friction=torsional_friction)


def _rest_opening(rest_opening: float, hand) -> float:
    """``rest_opening`` checked: a number > 0 (infinite: no limit, as for a hand without a
    finger travel), not given with a ``hand``."""
    if hand is not None:
        raise GraspInputError("give load_object a hand or a rest_opening, not both")
    if isinstance(rest_opening, bool) or not isinstance(rest_opening, int | float):
        raise GraspInputError(f"rest_opening must be a number [m], got {rest_opening!r}")
    if not float(rest_opening) > 0.0:
        raise GraspInputError(f"rest_opening must be > 0 m, got {rest_opening!r}")
    return float(rest_opening)


@lru_cache(maxsize=32)
def _load_source(
    text: str,
    scale: float,
    mass: float | None,
    density: float | None,
    collision: str,
    max_width: float,
):
    """The description of a registered name or file, built once per process and hand
    opening (a mesh's spatial index and a generated model are not rebuilt for every trial)."""
    if text in REGISTERED:
        if scale != 1.0:
            raise GraspInputError(f"scale applies to mesh files, not to {text!r}")
        return load_registered(text)
    if not _looks_like_file(text):
        raise GraspInputError(
            f"unknown object {text!r}; registered objects are {sorted(REGISTERED)}, or give "
            "an SDF, URDF or mesh file or a package:// URL"
        )
    suffix = Path(text).suffix.lower()
    if suffix in MESH_SUFFIXES:
        from drake_grasp.objects.from_mesh import load_mesh_object

        return load_mesh_object(
            text, mass=mass, density=density, scale=scale, collision=collision, max_width=max_width
        )
    if suffix in (".sdf", ".urdf"):
        if scale != 1.0:
            raise GraspInputError(f"scale applies to mesh files, not to {text!r}")
        from drake_grasp.objects.from_model import load_model_object

        return load_model_object(text, max_width=max_width)
    raise GraspInputError(
        f"{text!r}: unknown object file type {suffix!r}; expected .sdf, .urdf or a mesh "
        f"({', '.join(MESH_SUFFIXES)})"
    )


def _looks_like_file(text: str) -> bool:
    return text.startswith(("package://", "file://")) or Path(text).suffix != ""
