"""The Drake simulation: the scene, the LeafSystems (sensor, force and residual controllers), and
one grasp trial (docs/simulation.md, docs/systems.md). Names load pydrake's systems on first
use only."""

from drake_grasp._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        "trial_types": ["GraspTrial", "TrialResult", "Disturbance", "RegraspResult"],
        "trial": ["run_grasp_trial"],
        "scene": ["SceneConfig", "build_scene"],
        "contact_sensor": ["FingerContact", "ContactPoints", "FingerContactSensor"],
        "force_controller": ["GraspForceController"],
        "residual_controller": [
            "ResidualGraspController",
            "ParallelJawGeometry",
            "gripper_command_from_targets",
        ],
    },
)
