"""Sources of initial grasps: the seeded stand-in sampler, the learned policy, and loaders of
contacts and gripper poses from files (docs/learning.md)."""

from drake_grasp._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        "standin": [
            "InitialPose",
            "InitialGrasp",
            "sample_initial_poses",
            "sample_initial_grasps",
            "load_contacts",
            "load_gripper_poses",
        ],
    },
)
