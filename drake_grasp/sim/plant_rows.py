"""Where a joint's position and actuator sit in a model instance's vectors: what the scene and
the hands' drivers index the plant's q and actuation with."""

from __future__ import annotations


def position_row(position_names, joint: str) -> int:
    """The row of ``joint``'s (one-coordinate) position in an instance's q."""
    return next(i for i, n in enumerate(position_names) if n.rsplit("_", 1)[0] == joint)


def actuator_row(plant, instance, joint_name: str) -> int:
    """The row of ``joint_name``'s actuator in ``instance``'s actuation (actuator order)."""
    joint = plant.GetJointByName(joint_name, instance)
    joints = [
        plant.get_joint_actuator(i).joint().index() for i in plant.GetJointActuatorIndices(instance)
    ]
    return joints.index(joint.index())
