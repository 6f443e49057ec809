"""Initial grasps from a learned policy (docs/learning.md): the source behind
``drake-grasp run --policy learned|PATH.onnx``.

For grasp k (seeded by ``(seed, k)`` like the stand-in, so a batch grows without changing the
grasps already run) the object stands at a random table pose, the policy sees it (observation
of :mod:`drake_grasp.learning.spec`: table pose, the object's half extents and mass) and
chooses the gripper pose relative to the object and the squeeze; the gripper goes there
relative to the object as seen, which differs from the true object by the perception error of
:data:`~drake_grasp.learning.spec.PERCEPTION_ERROR` (the same model as in training). The
result is an :class:`~drake_grasp.initial.standin.InitialPose` in the grasp frame (``[dx, 0,
dz, yaw]``), exactly what :func:`~drake_grasp.initial.standin.sample_initial_poses` returns, so
the pipeline maps and closes it the same way.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.initial.standin import InitialPose
from drake_grasp.learning.policy import load_policy, policy_actions, shipped_policy_hand
from drake_grasp.learning.spec import (
    PERCEPTION_ERROR,
    action_to_pose,
    draw_perception_error,
    draw_table_pose,
    make_observation,
    object_features,
)


def policy_initial_poses(
    policy,
    num_grasps: int,
    seed: int = 0,
    grasp_object="cube",
    hand=None,
    perception_error=PERCEPTION_ERROR,
    first_id: int = 0,
) -> list[InitialPose]:
    """``num_grasps`` initial poses chosen by ``policy`` (``"learned"``, a path to an ONNX
    file, or a policy object: :func:`drake_grasp.learning.policy.load_policy`) for
    ``grasp_object`` (a name or :class:`~drake_grasp.objects.description.GraspObject`, with its
    mass and shape as the policy's observation). The squeeze is scaled to ``hand``'s force limit
    (the default hand when None)."""
    from drake_grasp.hands import DEFAULT_HAND, load_hand, rest_pose_hand
    from drake_grasp.objects.load import load_object

    if isinstance(num_grasps, bool) or not isinstance(num_grasps, int | np.integer):
        raise GraspInputError(f"num_grasps must be an integer >= 0, got {num_grasps!r}")
    if num_grasps < 0 or isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise GraspInputError(f"num_grasps and seed must be integers >= 0: {num_grasps}, {seed}")
    if seed < 0:
        raise GraspInputError(f"seed must be an integer >= 0, got {seed!r}")
    hand = load_hand(DEFAULT_HAND if hand is None else hand)
    if not hand.takes_gripper_poses:
        raise GraspInputError(
            f"policies choose a gripper pose and squeeze for a radial hand, not the {hand.name}"
        )
    if isinstance(policy, str) and policy == "learned" and hand.name != shipped_policy_hand():
        raise GraspInputError(
            f"the shipped policy was trained for the {shipped_policy_hand()}, not the "
            f"{hand.name}; use --policy standin or a policy trained for that hand"
        )
    actor = load_policy(policy)
    obj = load_object(grasp_object, hand=rest_pose_hand())
    max_force = hand.max_force
    features = object_features(obj)
    ids = range(first_id, first_id + int(num_grasps))
    rngs = [np.random.default_rng([int(seed), k, 1]) for k in ids]
    table_poses = [draw_table_pose(rng) for rng in rngs]
    errors = [draw_perception_error(rng, perception_error) for rng in rngs]
    if not rngs:
        return []
    observations = np.stack([make_observation(features, p) for p in table_poses])
    actions, clipped = policy_actions(actor, observations)
    poses = []
    for k, action, count, error in zip(ids, actions, clipped, errors):
        pose, squeeze = action_to_pose(action, features, max_force)
        poses.append(InitialPose(k, pose + error, squeeze, policy_clipped=int(count)))
    return poses
