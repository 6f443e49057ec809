"""A Gymnasium environment over the Drake grasp simulation: one episode = one grasp attempt.

:class:`GraspEnv` is a **contextual bandit**: :meth:`~GraspEnv.reset` puts an object on the
table (which registered object, its mass, its position and yaw on the table: the context) and
returns what a policy sees of it; :meth:`~GraspEnv.step` takes ONE action (the gripper pose
relative to the object and the squeeze, :mod:`drake_grasp.learning.spec`), runs one simulated
grasp attempt (approach, close, a short lift and hold in the Drake scene of
:mod:`drake_grasp.sim.scene`, object and hand from their descriptions) and ends the episode
(``terminated=True``) with the reward of that attempt. There is no sequential decision, so no
discounting or credit assignment: any black-box or bandit learner applies.

What the policy does not see: the **perception error** drawn at every reset
(:data:`~drake_grasp.learning.spec.PERCEPTION_ERROR`: 2 mm along the face, 1 mm in height,
0.5 degree of yaw, normal), by which the object truly stands elsewhere than seen; the gripper
goes where the policy asked relative to the SEEN object. Nothing privileged (no optimised grasp,
no residual) is in the observation. Since the palm pose is commanded relative to the object and
the table top is uniform, the object's table pose (x, y, yaw) does not change the physics: the
trial is simulated with the object at its rest pose and the gripper placed relative to it
(a policy must learn to ignore the table pose, as a real one must).

Reward of an attempt (weights :data:`REWARD_WEIGHTS`), from the simulated trial only:

* ``+1`` if the object was held (both fingers in contact, lifted by at least
  ``lift_height - held_tolerance``);
* ``- moment * min(1, eps_tau / (0.5 w^2))``: the moment residual (3.3) of the MEASURED
  contacts (:func:`drake_grasp.position.centring.unit_residuals`), normalised by
  ``0.5 w^2`` with ``w = 2 extent_y`` the object's width (two point contacts on opposite faces
  of a box reached along an axis yawed by psi have eps_tau = 0.5 w^2 tan^2(psi), so the
  normalised value is tan^2(psi) for them); the full penalty if a finger made no contact;
* ``- squeeze * max(0, ln(f / (target f*)))``: the squeeze f above ``target`` (1.5) times the
  object's bound f* = m g / (2 mu)
  (:meth:`~drake_grasp.objects.description.GraspObject.two_finger_bound`);
  below it the object slips out during the lift, which costs the held reward;
* ``-1`` (and nothing else) if the simulation failed (``info["status"]``).

The trial's lift and hold are SHORT to keep an episode cheap (:data:`TRIAL_OPTIONS`: lift 3 cm
in 0.3 s, hold 0.2 s, held tolerance 1 cm); its approach and closing are the default trial's
(:class:`~drake_grasp.sim.trial.GraspTrial`: 0.3 s from 3 cm above, close 0.4 s), so the
contacts the reward scores are those the pipeline reads after its closing (with the earlier
0.25 s closing, grasps yawed by 12.6 degrees measured 0.65-0.72 x the default closing's
residual, at 60 and 100 N). About
0.4 s of CPU per episode against ~0.8 s for the pipeline's default 2 s lift + 2 s hold.
"""

from __future__ import annotations

import math
from typing import ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from drake_grasp.errors import GraspInputError
from drake_grasp.hands import DEFAULT_HAND
from drake_grasp.learning.spec import (
    ACTION_SIZE,
    OBSERVATION_HIGH,
    OBSERVATION_LOW,
    PERCEPTION_ERROR,
    action_to_pose,
    draw_perception_error,
    draw_table_pose,
    make_observation,
    object_features,
    pose_in_object_frame,
)

#: GraspTrial fields of an episode's attempt (see the module docstring): the lift and hold are
#: shortened; the approach and the closing are the default trial's.
TRIAL_OPTIONS = {
    "lift_height": 0.03,
    "lift_duration": 0.3,
    "hold_duration": 0.2,
    "held_tolerance": 0.01,
}
#: Reward weights and the squeeze target (multiples of the object's bound m g / (2 mu)).
REWARD_WEIGHTS = {"held": 1.0, "moment": 5.0, "squeeze": 0.25, "squeeze_target": 1.5}


class GraspEnv(gymnasium.Env):
    """One simulated grasp attempt per episode (a contextual bandit; module docstring).

    Args:
        objects: registered object names drawn uniformly at every reset.
        hand: the hand description (its force limit scales the squeeze action).
        mass_range: the object's mass is its own times a factor uniform in this range.
        perception_error: standard deviations (dx [m], dz [m], yaw [rad]) of the unseen pose
            error (zeros: the policy sees the object exactly).
        trial_options: GraspTrial fields replacing :data:`TRIAL_OPTIONS`.
        reward_weights: entries replacing :data:`REWARD_WEIGHTS`.
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(
        self,
        objects: tuple[str, ...] = ("cube", "hexagonal_prism"),
        hand: str = DEFAULT_HAND,
        mass_range: tuple[float, float] = (0.5, 1.5),
        perception_error=PERCEPTION_ERROR,
        trial_options: dict | None = None,
        reward_weights: dict | None = None,
    ):
        from drake_grasp.hands import load_hand
        from drake_grasp.objects.load import load_object
        from drake_grasp.trials import rest_opening

        if isinstance(objects, str):
            objects = (objects,)
        if not objects:
            raise GraspInputError("objects must name at least one registered object")
        self.objects = tuple(objects)
        self._base = {name: load_object(name) for name in self.objects}
        self._features = {name: object_features(obj) for name, obj in self._base.items()}
        self.hand = load_hand(hand)
        self._rest_opening = rest_opening()
        low, high = (float(v) for v in mass_range)
        if not 0.0 < low <= high:
            raise GraspInputError(f"mass_range must be 0 < low <= high, got {mass_range!r}")
        self.mass_range = (low, high)
        self.perception_error = np.asarray(perception_error, dtype=float)
        if self.perception_error.shape != (3,) or np.any(self.perception_error < 0.0):
            raise GraspInputError(
                f"perception_error must be three standard deviations >= 0, got {perception_error!r}"
            )
        self.trial_options = {**TRIAL_OPTIONS, **(trial_options or {})}
        unknown = set(reward_weights or {}) - set(REWARD_WEIGHTS)
        if unknown:
            raise GraspInputError(f"unknown reward weights {sorted(unknown)}")
        self.reward_weights = {**REWARD_WEIGHTS, **(reward_weights or {})}
        self.observation_space = spaces.Box(OBSERVATION_LOW, OBSERVATION_HIGH, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(ACTION_SIZE,), dtype=np.float32)
        self._context = None
        self._observation = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Draw a context (object, mass, table pose, unseen perception error); return
        ``(observation, info)``. ``options={"object": name}`` fixes the object."""
        super().reset(seed=seed)
        rng = self.np_random
        name = self.objects[int(rng.integers(len(self.objects)))]
        if options and "object" in options:
            name = options["object"]
            if name not in self._base:
                raise GraspInputError(f"object {name!r} is not one of {self.objects}")
        mass = self._base[name].mass * float(rng.uniform(*self.mass_range))
        table_pose = draw_table_pose(rng)
        error = draw_perception_error(rng, self.perception_error)
        features = self._features[name].copy()
        features[3] = mass
        self._context = {"object": name, "mass": mass, "error": error, "features": features}
        self._observation = make_observation(features, table_pose)
        return self._observation.copy(), {"object": name, "mass": mass}

    def step(self, action):
        """One grasp attempt; returns ``(observation, reward, True, False, info)``."""
        if self._context is None:
            raise GraspInputError("call reset() before step()")
        from drake_grasp.position.centring import unit_residuals
        from drake_grasp.sim.trial import GraspTrial, run_grasp_trial

        context = self._context
        grasp_object = self._base[context["object"]].with_overrides(mass=context["mass"])
        pose_G, squeeze = action_to_pose(action, context["features"], self.hand.max_force)
        executed_G = pose_G + context["error"]
        result = run_grasp_trial(
            GraspTrial(
                object=context["object"],
                hand=self.hand.name,
                mass=context["mass"],
                initial_gripper_pose=pose_in_object_frame(executed_G, grasp_object),
                squeeze_force=squeeze,
                **self.trial_options,
            ),
            self.hand,  # resolved once, in __init__
            self._rest_opening,
        )
        bound = grasp_object.two_finger_bound()
        info = {
            "object": context["object"],
            "status": result.status,
            "held": bool(result.held),
            "squeeze": squeeze,
            "squeeze_ratio": squeeze / bound,
            "pose": pose_G,
            "executed_pose": executed_G,
            "force_residual": math.nan,
            "moment_residual": math.nan,
        }
        w = self.reward_weights
        if result.status != "ok":
            reward = -1.0
        else:
            contacts = list(result.contacts)
            width = 2.0 * float(context["features"][1])
            normalised = 1.0
            if contacts and all(c.in_contact for c in contacts):
                eps_f, eps_tau = unit_residuals(
                    [c.position for c in contacts], [c.normal for c in contacts]
                )
                info["force_residual"], info["moment_residual"] = eps_f, eps_tau
                normalised = min(1.0, eps_tau / (0.5 * width**2))
            excess = max(0.0, math.log(max(squeeze, 1e-9) / (w["squeeze_target"] * bound)))
            reward = (
                w["held"] * float(result.held) - w["moment"] * normalised - w["squeeze"] * excess
            )
        info["reward"] = reward
        self._context = None
        return self._observation.copy(), float(reward), True, False, info
