"""Protocol presets: the field's labelling protocols as typed configurations (YAML).

A :class:`Preset` is everything ``drake-grasp label --protocol`` needs beyond the grasps: the
simulated mechanism (``lift``, ``shake`` or ``disturb6``, :mod:`drake_grasp.sim.protocols`),
its numbers, the friction, squeeze and closing it asks for, the success rule and where each
number comes from. The shipped presets are YAML files in ``drake_grasp/field/preset_files/``
(:data:`PRESET_NAMES`); ``--protocol NAME`` takes one of them and ``--protocol PATH.yaml`` a
user's copy (``drake-grasp label --print-protocol NAME`` prints one to start from). A file
is read typed (:func:`drake_grasp.typed_config.load_yaml`, i.e. pydrake's
``yaml_load_typed``): an unknown key or a value of the wrong type is a GraspInputError naming
it. A field a file leaves out keeps its default here, and the defaults are the sources' own
numbers (:class:`~drake_grasp.sim.protocols.Shake`, :class:`~drake_grasp.sim.protocols.
Disturb6`, :data:`~drake_grasp.field.protocols.LABEL_TRIAL`): each number has one home.

No ``from __future__ import annotations``: pydrake's ``yaml_load_typed`` reads the fields'
types from ``dataclasses.fields``.
"""

import dataclasses
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from drake_grasp.errors import GraspInputError
from drake_grasp.field.protocols import LABEL_TRIAL, ProtocolSpec
from drake_grasp.sim.protocols import PROTOCOLS as MECHANISMS
from drake_grasp.sim.protocols import Disturb6, Shake
from drake_grasp.sim.trial_types import OBJECT_DURING_CLOSING

#: The shipped presets (``drake_grasp/field/preset_files/<name>.yaml``).
PRESET_NAMES = ("lift", "shake", "disturb6", "acronym", "graspgen", "dexgraspnet", "dexgraspbench")

#: The success rules (:attr:`Preset.success`).
SUCCESS_RULES = ("all_fingers", "any_contact")

#: The object during the closing (:attr:`Preset.object_during_closing`): the trial's.
CLOSING_MODES = OBJECT_DURING_CLOSING

_SHAKE, _PUSH = Shake(), Disturb6()


@dataclass
class ShakeSettings:
    """The ``shake`` mechanism's motion: the hand moves along each of its axes, then turns
    about each, each leg ``cycles`` periods of ``(stroke / 2)(1 - cos 2 pi f t)``
    (:class:`drake_grasp.sim.protocols.Shake`, whose defaults these are)."""

    #: Stroke [m] of the translation legs.
    translation_stroke: float = _SHAKE.translation_stroke
    #: Frequency [Hz] of the translation legs.
    translation_frequency: float = _SHAKE.translation_frequency
    #: Stroke [rad] of the rotation legs.
    rotation_stroke: float = _SHAKE.rotation_stroke
    #: Frequency [Hz] of the rotation legs.
    rotation_frequency: float = _SHAKE.rotation_frequency
    #: Periods per leg.
    cycles: int = _SHAKE.cycles

    def to_sim(self) -> Shake:
        return Shake(**dataclasses.asdict(self)).validated()


@dataclass
class PushSettings:
    """The ``disturb6`` mechanism: gravity off, the hand held, a force of m x
    ``acceleration`` on the object's centre of mass along each direction in turn
    (:class:`drake_grasp.sim.protocols.Disturb6`, whose defaults these are: DexGraspBench)."""

    #: Force per kilogram [m/s^2].
    acceleration: float = _PUSH.acceleration
    #: Seconds each push acts.
    duration: float = _PUSH.duration
    #: Fail when the object moves more than this [m] (null: no threshold).
    max_translation: float | None = _PUSH.max_translation
    #: Fail when it turns more than this [degrees] (null: no threshold).
    max_rotation_deg: float | None = _PUSH.max_rotation_deg
    #: The directions, normalised by the simulation (empty: +x, -x, +y, -y, +z, -z).
    directions: list[list[float]] = field(default_factory=list)
    #: Their frame: ``world``, ``hand`` (the gripper frame) or ``object``.
    frame: str = _PUSH.frame
    #: Seconds held (gravity off) before the first push, after the trial's squeeze.
    settle: float = _PUSH.settle
    #: The first push begins this many seconds after the fingers started closing, the grasp
    #: held for what is left (null: no such wait; ``settle`` is added in either case).
    start_after_close: float | None = _PUSH.start_after_close

    def to_sim(self) -> Disturb6:
        return Disturb6(**dataclasses.asdict(self)).validated()


@dataclass
class Preset:
    """A labelling protocol as a typed configuration (module docstring)."""

    #: The preset's name: the results column is ``held_<name>``.
    name: str = "custom"
    #: One line on what it reproduces.
    description: str = ""
    #: Where its numbers come from (repository and file, paper, or "ours").
    source: str = ""
    #: True when the numbers were fitted to a dataset's labels (then ``fit`` says how):
    #: a fitted preset reproduces the labels it was fitted to, not physics.
    fitted: bool = False
    #: How it was fitted (data, parameters, cross-validation, score), or empty; a preset
    #: with ``fitted: true`` and an empty ``fit`` is refused.
    fit: str = ""
    #: The simulated mechanism after the closing: ``lift``, ``shake`` or ``disturb6``.
    protocol: str = "lift"
    #: Coulomb friction of the object (null: the grasp file's, else the object's); the
    #: command line's ``--friction`` wins over it.
    friction: float | None = None
    #: Squeeze per finger [N] (null: the hand's effort limit); ``--squeeze`` wins.
    squeeze: float | None = None
    #: The object while the fingers close: ``free`` (floating, as FleX, Isaac and MuJoCo
    #: close) or ``held`` (locked until the closing ends).
    object_during_closing: str = "free"
    #: |g| [m/s^2] of the lift and the shake (null: 9.81; 0: weightless, as a FleX grasp
    #: scene of ACRONYM's group runs); ``disturb6`` runs without gravity whatever this says.
    gravity: float | None = None
    #: Simulation time step [s].
    time_step: float = LABEL_TRIAL["time_step"]
    #: The lift of ``lift`` and ``shake``: seconds to raise the hand 10 cm.
    lift_duration: float = LABEL_TRIAL["lift_duration"]
    #: Seconds held after the lift.
    hold_duration: float = LABEL_TRIAL["hold_duration"]
    #: Held at the end when ``all_fingers`` touch the object, or when ``any_contact`` (any
    #: finger) does; and, for every rule, the object was not dropped and no threshold failed.
    success: str = "all_fingers"
    #: The ``shake`` mechanism's motion.
    shake: ShakeSettings = field(default_factory=ShakeSettings)
    #: The ``disturb6`` mechanism's pushes.
    pushes: PushSettings = field(default_factory=PushSettings)

    def validated(self) -> "Preset":
        """Self, or GraspInputError naming the field that is wrong."""
        from drake_grasp.typed_config import check_fields

        check_fields(self, Preset, f"preset {self.name!r}")
        if not self.name or not all(c.isalnum() or c in "_-" for c in self.name):
            raise GraspInputError(
                f"preset name must be letters, digits, '_' or '-', got {self.name!r}"
            )
        for attribute, allowed in (
            ("protocol", MECHANISMS),
            ("success", SUCCESS_RULES),
            ("object_during_closing", CLOSING_MODES),
        ):
            if getattr(self, attribute) not in allowed:
                raise GraspInputError(
                    f"preset {self.name!r}: {attribute} must be one of {list(allowed)}, "
                    f"got {getattr(self, attribute)!r}"
                )
        if self.fitted and not self.fit.strip():
            raise GraspInputError(
                f"preset {self.name!r}: fitted is true but fit is empty: say what it was "
                "fitted to (the data, the sample, the parameters, the score)"
            )
        if self.success == "any_contact" and self.protocol != "disturb6":
            raise GraspInputError(
                f"preset {self.name!r}: success 'any_contact' needs protocol 'disturb6' (a lift "
                "or shake is judged by the object following the hand)"
            )
        for attribute in ("friction", "squeeze"):
            value = getattr(self, attribute)
            if value is not None and not float(value) > 0.0:
                raise GraspInputError(f"preset {self.name!r}: {attribute} must be > 0, got {value}")
        if self.gravity is not None and not float(self.gravity) >= 0.0:
            raise GraspInputError(f"preset {self.name!r}: gravity must be >= 0, got {self.gravity}")
        for attribute in ("time_step", "lift_duration", "hold_duration"):
            if not float(getattr(self, attribute)) > 0.0:
                raise GraspInputError(
                    f"preset {self.name!r}: {attribute} must be > 0, got {getattr(self, attribute)}"
                )
        self.shake.to_sim()
        self.pushes.to_sim()
        return self

    def simulates_defaults(self) -> bool:
        """True when the mechanism runs at the simulation's own numbers (only the name,
        friction, squeeze, closing, time step, lift or hold differ; the refine pipeline takes
        the last three from the preset): what ``--refine``'s pipeline can validate."""
        bare = Preset(protocol=self.protocol, success=self.success)
        return (
            all(getattr(self, name) == getattr(bare, name) for name in ("shake", "pushes"))
            and self.success == "all_fingers"
        )

    @property
    def column(self) -> str:
        return f"held_{self.name}"

    def spec(self) -> ProtocolSpec:
        """The :class:`~drake_grasp.field.protocols.ProtocolSpec` the labeller reads."""
        import math

        pushes = self.pushes.to_sim()
        if self.protocol == "disturb6":
            return ProtocolSpec(
                name=self.name,
                gravity=False,
                lift_height=0.0,
                lift_duration=0.0,
                hold_duration=0.0,
                acceleration=pushes.acceleration,
                force_directions=tuple(tuple(map(float, d)) for _, d in pushes.unit_directions()),
                force_duration=pushes.duration,
                max_displacement=pushes.max_translation,
                max_rotation=(
                    None
                    if pushes.max_rotation_deg is None
                    else math.radians(pushes.max_rotation_deg)
                ),
                source=self.source,
            )
        return ProtocolSpec(
            name=self.name,
            lift_duration=self.lift_duration,
            hold_duration=self.hold_duration,
            shake=self.shake.to_sim().legs() if self.protocol == "shake" else (),
            source=self.source,
        )

    def trial_fields(self) -> dict:
        """The :class:`~drake_grasp.sim.trial.GraspTrial` fields this preset sets."""
        return {
            "protocol": self.protocol,
            "object_during_closing": self.object_during_closing,
            "shake": self.shake.to_sim(),
            "disturb6": self.pushes.to_sim(),
            "time_step": float(self.time_step),
            "lift_duration": float(self.lift_duration),
            "hold_duration": float(self.hold_duration),
            **({} if self.gravity is None else {"gravity": float(self.gravity)}),
        }

    def to_yaml(self) -> str:
        """Every field as YAML, nulls written out (a left-out optional field would read back
        as its default): a file to copy and change; :func:`load_preset` reads it back equal."""
        import yaml

        header = f"# drake-grasp protocol preset {self.name!r} (docs/labelling.md, Presets)\n"
        body = yaml.safe_dump(
            dataclasses.asdict(self), sort_keys=False, default_flow_style=None, width=100
        )
        return header + body


def preset_path(name: str) -> Path:
    """The shipped YAML of the preset ``name``."""
    return Path(str(resources.files("drake_grasp.field") / "preset_files" / f"{name}.yaml"))


def load_preset(name_or_path) -> Preset:
    """A shipped preset by name, or a user's YAML file (a path ending in ``.yaml`` /
    ``.yml``); GraspInputError naming an unknown preset, an unknown key or a wrong type."""
    from drake_grasp.typed_config import load_yaml

    if isinstance(name_or_path, Preset):
        return name_or_path.validated()
    text = str(name_or_path)
    if text in PRESET_NAMES:
        return load_yaml(preset_path(text), Preset).validated()
    if Path(text).suffix.lower() in (".yaml", ".yml"):
        return load_yaml(text, Preset).validated()
    raise GraspInputError(
        f"unknown protocol {text!r}; expected one of {list(PRESET_NAMES)} or a PATH.yaml"
    )


def with_params(preset: Preset, params: dict) -> Preset:
    """A copy of ``preset`` with ``params`` set: keys are field names, nested ones dotted
    (``shake.translation_stroke``); values are checked as a file's would be."""
    from drake_grasp.typed_config import from_mapping

    data = dataclasses.asdict(preset)
    for key, value in params.items():
        *parents, leaf = key.split(".")
        target = data
        for part in parents:
            if not isinstance(target.get(part), dict):
                raise GraspInputError(f"unknown preset parameter {key!r}")
            target = target[part]
        if leaf not in target:
            raise GraspInputError(f"unknown preset parameter {key!r}")
        target[leaf] = value
    return from_mapping(Preset, data, f"preset {preset.name!r}").validated()


__all__ = [
    "CLOSING_MODES",
    "PRESET_NAMES",
    "SUCCESS_RULES",
    "Preset",
    "PushSettings",
    "ShakeSettings",
    "load_preset",
    "preset_path",
    "with_params",
]
