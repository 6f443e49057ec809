"""Description files of every closing family: :func:`load_description`.

A description file names its closing family in its ``family`` key (default ``prismatic``,
read by :mod:`drake_grasp.hands.description`, the family that needs no Python). For the
families that need Python, ``linkage`` and ``radial``, :func:`load_description` reads that
key first, then the rest of the file typed (``yaml_load_typed``, through
:func:`drake_grasp.typed_config.load_yaml`, so that an unknown or ill-typed field is a
GraspInputError naming it) into the family's description and builds the hand with the
family's constructor:

* ``linkage`` (:class:`LinkageDescription`): one driving joint moving two pads through a
  four-bar linkage per side, :class:`~drake_grasp.hands.robotiq.RobotiqHand` built from a
  :class:`~drake_grasp.hands.robotiq.LinkageSpec` (models/robotiq_2f_85.yaml);
* ``radial`` (:class:`RadialDescription`): n prismatic fingers closing towards the palm axis,
  :meth:`~drake_grasp.hands.radial.RadialHand.from_model` (models/three_finger.yaml).

The model path is relative to the description file, as in the prismatic family. Pydrake's
YAML reader takes neither tuples nor frozen dataclasses, so a family's description is a
mutable twin of its spec whose fields not given in the file keep the spec's defaults (the spec
stays their one source).
"""

# No ``from __future__ import annotations``: yaml_load_typed reads the field types.
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from drake_grasp.errors import GraspInputError
from drake_grasp.hands.description import (
    HandDescription,
    check_family,
    describe,
    model_url,
    read_description,
)
from drake_grasp.hands.robotiq import LinkageSpec

#: The spec whose defaults a linkage description keeps for the fields it does not give.
_LINKAGE = LinkageSpec()


@dataclass
class LinkageDescription:
    """A ``linkage`` description file: :class:`~drake_grasp.hands.robotiq.LinkageSpec`'s
    fields (documented there) as YAML writes them; those not given keep LinkageSpec's
    defaults (the 2F-85's), except ``name`` and ``model``, which the file must give; a
    ``joint_multipliers`` given replaces the default mapping.

    Attributes:
        family: ``"linkage"``.
        name: the hand's name.
        model: the model file (``package://``, ``file://`` or relative to the file's folder).
        base_body: the body the palm carriage drives (its frame is H).
        sides: per finger, [outer-knuckle joint, inner knuckle body, inner finger body].
        side_bodies: per finger, its bodies (the inner finger first).
        driving_joint: the one actuated joint.
        joint_multipliers: every linkage joint -> its angle per unit of the driving angle.
        pad_prefix: the name prefix of the pad geometries among a finger's collisions.
        finger_labels: log-column prefixes, per finger.
        grip_force_range: the stand-in's squeeze per pad [N] as [low, high].
    """

    family: str = "linkage"
    name: str = ""
    model: str = ""
    base_body: str = _LINKAGE.base_body
    sides: list[list[str]] = field(default_factory=lambda: [list(s) for s in _LINKAGE.sides])
    side_bodies: list[list[str]] = field(
        default_factory=lambda: [list(s) for s in _LINKAGE.side_bodies]
    )
    driving_joint: str = _LINKAGE.driving_joint
    joint_multipliers: dict[str, float] = field(
        default_factory=lambda: dict(_LINKAGE.joint_multipliers)
    )
    pad_prefix: str = _LINKAGE.pad_prefix
    finger_labels: list[str] = field(default_factory=lambda: list(_LINKAGE.finger_labels))
    grip_force_range: list[float] = field(default_factory=lambda: list(_LINKAGE.grip_force_range))


@dataclass
class RadialDescription:
    """A ``radial`` description file (the fingers are the model's ``finger_<i>_joint`` /
    ``finger_<i>``, their axes, travel, force and fingertips read from it).

    Attributes:
        family: ``"radial"``.
        name: the hand's name.
        model: the model file (``package://``, ``file://`` or relative to the file's folder).
    """

    family: str = "radial"
    name: str = ""
    model: str = ""


def _required(description, folder: Path | None) -> str:
    """The description's model URL; GraspInputError when it names no hand or no model."""
    if not description.name:
        raise GraspInputError("name: the description names no hand")
    return model_url(description, folder)


def linkage_spec(description: LinkageDescription, folder: Path | None = None) -> LinkageSpec:
    """The :class:`LinkageSpec` of a linkage description (its shapes checked, naming the
    field; the model's facts are checked by the hand)."""
    url = _required(description, folder)
    count = len(description.sides)
    for key in ("side_bodies", "finger_labels"):
        if len(getattr(description, key)) != count:
            raise GraspInputError(
                f"{key}: one entry per side ({count} in sides), got {getattr(description, key)}"
            )
    for i, side in enumerate(description.sides):
        if len(side) != 3:
            raise GraspInputError(
                f"sides[{i}]: [outer-knuckle joint, inner knuckle body, inner finger body], "
                f"got {side}"
            )
    low_high = description.grip_force_range
    if len(low_high) != 2 or not 0.0 < low_high[0] <= low_high[1]:
        raise GraspInputError(f"grip_force_range: [low, high] with 0 < low <= high, got {low_high}")
    if description.driving_joint not in description.joint_multipliers:
        raise GraspInputError(
            f"joint_multipliers: no entry for the driving joint {description.driving_joint!r}"
        )
    return LinkageSpec(
        name=description.name,
        model_url=url,
        base_body=description.base_body,
        sides=tuple((s[0], s[1], s[2]) for s in description.sides),
        side_bodies=tuple(tuple(b) for b in description.side_bodies),
        driving_joint=description.driving_joint,
        joint_multipliers=tuple((j, float(m)) for j, m in description.joint_multipliers.items()),
        pad_prefix=description.pad_prefix,
        finger_labels=tuple(description.finger_labels),
        grip_force_range=(float(low_high[0]), float(low_high[1])),
    )


def _linkage(path: str):
    from drake_grasp.hands.robotiq import RobotiqHand
    from drake_grasp.typed_config import load_yaml

    # A mapping the file gives (joint_multipliers) replaces the default, not merges into it.
    description = load_yaml(path, LinkageDescription, retain_map_defaults=False)
    return RobotiqHand.from_model(linkage_spec(description, _folder(path)))


def _radial(path: str):
    from drake_grasp.hands.radial import RadialHand
    from drake_grasp.typed_config import load_yaml

    description = load_yaml(path, RadialDescription)
    return RadialHand.from_model(_required(description, _folder(path)), description.name)


def _folder(path: str) -> Path:
    return Path(path).parent


#: The families that need Python: family -> loader of a description file's path.
LOADERS = {"linkage": _linkage, "radial": _radial}


def file_family(path) -> str:
    """The ``family`` key of the description file ``path`` (``prismatic`` when absent);
    GraspInputError naming the field when it is not a string."""
    from drake_grasp.typed_config import read_yaml_data

    family = read_yaml_data(path, HandDescription).get("family", "prismatic")
    if not isinstance(family, str):
        raise GraspInputError(f"family must be a string, got {family!r}")
    return family


@lru_cache(maxsize=32)
def _load_cached(path: str, mtime: float):
    del mtime  # part of the cache key only: an edited file is read again
    try:
        family = file_family(path)
        check_family(family)
        if family in LOADERS:
            return LOADERS[family](path)
        return describe(read_description(path), Path(path).parent, path)
    except GraspInputError as exc:
        raise GraspInputError(f"{path}: {exc}") from None


def load_description(path):
    """The hand described by the YAML file ``path``: its ``family`` key read first, then the
    family's fields (a :class:`~drake_grasp.hands.description.DescribedHand` for the
    prismatic family, the family's hand for :data:`LOADERS`); cached per file and
    modification time."""
    file = Path(path).expanduser().resolve()
    if not file.is_file():
        raise GraspInputError(f"hand description not found: {str(path)!r}")
    return _load_cached(str(file), file.stat().st_mtime)


__all__ = [
    "LOADERS",
    "LinkageDescription",
    "RadialDescription",
    "file_family",
    "linkage_spec",
    "load_description",
]
