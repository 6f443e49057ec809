"""drake_grasp: turn a rough robotic grasp into a good one.

The public API (GUIDE section 2). Names are resolved lazily on first access so that
``import drake_grasp`` stays cheap and numpy-only users never load pydrake (importing
pydrake's systems costs most of a second).
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    "errors": [
        "GraspInputError",
        "InfeasibleGraspError",
        "InaccurateSolutionError",
        "UndecidableGraspError",
    ],
    "mechanics.contact": ["Contact", "ContactModel", "selection_matrix"],
    "mechanics.grasp": ["Grasp"],
    "mechanics.cones": ["pyramid_edges", "pyramid_matrix"],
    "mechanics.quality": [
        "minimum_singular_value",
        "ellipsoid_volume",
        "isotropy_index",
        "centroid_distance",
        "is_force_closure",
        "epsilon_metric",
        "singular_values",
        "force_closure_margin",
        "ForceClosureMargin",
        "two_finger_force_closure_geometric",
        "primitive_wrenches",
    ],
    "force.optimizer": ["optimize_grasp_forces", "GraspForceOptimizer", "ForceSolution"],
    "geometry.shapes": ["Shape"],
    "geometry.box": ["Box"],
    "geometry.polyhedron": ["ConvexPolyhedron"],
    "geometry.ellipsoid": ["Sphere", "Ellipsoid"],
    "geometry.mesh": ["MeshShape"],
    "mechanics.residuals": [
        "force_residual",
        "force_residual_vector",
        "moment_residual",
        "moment_residual_vector",
        "force_residual_jacobian",
        "moment_residual_jacobian",
    ],
    "position.controllers": [
        "optimize_contact_positions",
        "optimize_contact_positions_batch",
        "PositionSolution",
        "BatchPositionSolution",
        "ContactPositionController",
        "ControllerStep",
    ],
    "sim.contact_sensor": ["FingerContact", "ContactPoints", "FingerContactSensor"],
    "sim.force_controller": ["GraspForceController"],
    "sim.residual_controller": [
        "ResidualGraspController",
        "ParallelJawGeometry",
        "gripper_command_from_targets",
    ],
    "objects": ["GraspObject", "load_object"],
    "hands": ["load_hand", "ParallelJawHand", "RadialHand"],
    "sim.scene": ["SceneConfig", "build_scene", "configure_parser"],
    "sim.trial": [
        "Disturbance",
        "RegraspResult",
        "run_trial_and_report",
        "GraspTrial",
        "TrialResult",
        "run_grasp_trial",
    ],
    "initial.standin": [
        "InitialPose",
        "InitialGrasp",
        "sample_initial_poses",
        "sample_initial_grasps",
        "load_contacts",
        "load_gripper_poses",
    ],
    "pipeline.config": ["PipelineConfig"],
    "pipeline.run": ["run_pipeline"],
    "pipeline.stages": ["process_grasp"],
    "pipeline.demo": ["demo_tables"],
    "force.point_models": ["optimize_point_forces", "optimize_pad_forces", "point_contact_grasp"],
}

_NAME_TO_MODULE = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_NAME_TO_MODULE)


def __getattr__(name: str):
    module = _NAME_TO_MODULE.get(name)
    if module is None:
        raise AttributeError(f"module 'drake_grasp' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"drake_grasp.{module}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
