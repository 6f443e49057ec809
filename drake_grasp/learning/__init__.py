"""Learning-based initial grasps (docs/learning.md): the Gymnasium environment
(:class:`GraspEnv`), the observation/action spec (:mod:`drake_grasp.learning.spec`), tiny
numpy policies and their ONNX export / onnxruntime loading (:mod:`drake_grasp.learning.policy`),
the cross-entropy-method trainer (:mod:`drake_grasp.learning.cem`) and the shipped policy
(``policy.onnx`` + ``policy.json``, ``drake-grasp run --policy learned``)."""

from __future__ import annotations

from drake_grasp.learning.env import GraspEnv
from drake_grasp.learning.policy import MLPPolicy, OnnxPolicy, load_policy

__all__ = ["GraspEnv", "MLPPolicy", "OnnxPolicy", "load_policy"]
