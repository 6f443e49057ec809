"""Hands as data: what the scene, the sampler and the pipeline need of a gripper.

:func:`load_hand` returns a hand description by name. A description says which model to load,
which joints move the palm and the fingers, which bodies are the fingers (their collision
geometry is what touches the object), how the fingers are commanded and their force and stroke
limits; the limits are read from the model file, so the SDF is their one source. The interface
every description implements is listed in :mod:`drake_grasp.hands.radial`.
Implemented: ``"parallel_jaw"`` (:class:`~drake_grasp.hands.parallel_jaw.ParallelJawHand`) and
``"three_finger"`` (:class:`~drake_grasp.hands.radial.RadialHand` read from
models/three_finger_gripper.sdf) and ``"allegro"`` (:class:`~drake_grasp.hands.allegro.AllegroHand`,
Drake's Allegro model on our palm carriage; fingertip IK and J^T f torques, docs/allegro.md).
"""

from __future__ import annotations

from drake_grasp.errors import GraspInputError
from drake_grasp.hands.allegro import AllegroHand
from drake_grasp.hands.parallel_jaw import ParallelJawHand
from drake_grasp.hands.radial import RadialHand

#: The hand of a run, a trial and the environment when none is named.
DEFAULT_HAND = "parallel_jaw"

#: Hand name -> constructor (a new hand registers here: the CLI's --hand choices come from it).
HANDS = {
    "parallel_jaw": ParallelJawHand.from_model,
    "three_finger": RadialHand.from_model,
    "allegro": AllegroHand.from_model,
}


def load_hand(name_or_hand=DEFAULT_HAND):
    """The hand description named ``name_or_hand`` (a description is returned as it is)."""
    if isinstance(name_or_hand, RadialHand | AllegroHand):
        return name_or_hand
    if not isinstance(name_or_hand, str) or name_or_hand not in HANDS:
        raise GraspInputError(f"unknown hand {name_or_hand!r}; expected one of {sorted(HANDS)}")
    return HANDS[name_or_hand]()


__all__ = ["DEFAULT_HAND", "HANDS", "AllegroHand", "ParallelJawHand", "RadialHand", "load_hand"]
