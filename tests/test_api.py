"""The public API: the top-level names (GUIDE section 2), each subpackage's documented names,
every one resolvable, and ``import drake_grasp`` cheap (no pydrake until a name needs it)."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys

import pytest

import drake_grasp

TOP_LEVEL = [
    "Box",
    "Contact",
    "ContactModel",
    "ConvexPolyhedron",
    "Ellipsoid",
    "ForceSolution",
    "Grasp",
    "GraspForceOptimizer",
    "GraspObject",
    "GraspTrial",
    "PositionSolution",
    "Sphere",
    "TrialResult",
    "centroid_distance",
    "ellipsoid_volume",
    "epsilon_metric",
    "is_force_closure",
    "isotropy_index",
    "load_hand",
    "load_object",
    "minimum_singular_value",
    "optimize_contact_positions",
    "optimize_grasp_forces",
    "run_grasp_trial",
]

SUBPACKAGES = {
    "mechanics": [
        "Contact",
        "ContactModel",
        "ForceClosureMargin",
        "Grasp",
        "centroid_distance",
        "cone_violation",
        "ellipsoid_volume",
        "epsilon_metric",
        "force_closure_margin",
        "force_residual",
        "force_residual_jacobian",
        "force_residual_vector",
        "is_force_closure",
        "isotropy_index",
        "minimum_singular_value",
        "moment_residual",
        "moment_residual_jacobian",
        "moment_residual_vector",
        "primitive_wrenches",
        "pyramid_edges",
        "pyramid_matrix",
        "pyramid_violation",
        "selection_matrix",
        "singular_values",
        "two_finger_force_closure_geometric",
    ],
    "force": [
        "ForceSolution",
        "GraspForceOptimizer",
        "optimize_grasp_forces",
        "optimize_pad_forces",
        "optimize_point_forces",
        "point_contact_grasp",
    ],
    "geometry": ["Box", "ConvexPolyhedron", "Ellipsoid", "MeshShape", "Shape", "Sphere"],
    "position": [
        "BatchPositionSolution",
        "ContactPositionController",
        "ControllerStep",
        "PositionSolution",
        "optimize_contact_positions",
        "optimize_contact_positions_batch",
    ],
    "hands": [
        "DEFAULT_HAND",
        "ENTRY_POINT_GROUP",
        "HANDS",
        "AllegroHand",
        "DescribedHand",
        "Hand",
        "PandaHand",
        "ParallelJawHand",
        "RadialHand",
        "RobotiqHand",
        "hand_names",
        "load_hand",
        "load_description",
        "plugin_hands",
        "register_hand",
        "resolve_hand_spec",
        "rest_pose_hand",
    ],
    "sim": [
        "ContactPoints",
        "Disturbance",
        "FingerContact",
        "FingerContactSensor",
        "GraspForceController",
        "GraspTrial",
        "ParallelJawGeometry",
        "RegraspResult",
        "ResidualGraspController",
        "SceneConfig",
        "TrialResult",
        "build_scene",
        "gripper_command_from_targets",
        "run_grasp_trial",
    ],
    "trials": [
        "build_scene",
        "grasp_object",
        "resolve",
        "rest_opening",
        "run_grasp_trial",
        "run_trial_and_report",
        "validated",
    ],
    "pipeline": ["PipelineConfig", "demo_tables", "process_grasp", "run_pipeline"],
    "initial": [
        "InitialGrasp",
        "InitialPose",
        "load_contacts",
        "load_gripper_poses",
        "sample_initial_grasps",
        "sample_initial_poses",
    ],
}


def test_top_level_names_are_pinned():
    assert sorted(drake_grasp.__all__) == sorted(TOP_LEVEL)
    assert set(dir(drake_grasp)) >= set(TOP_LEVEL)


@pytest.mark.parametrize("package", sorted(SUBPACKAGES))
def test_subpackage_names_are_pinned_and_resolve(package):
    module = importlib.import_module(f"drake_grasp.{package}")
    assert sorted(module.__all__) == sorted(SUBPACKAGES[package])
    for name in module.__all__:
        value = getattr(module, name)
        assert value is not None, name


def test_every_top_level_name_is_its_subpackage_object():
    """One definition per name: the top level hands out the subpackage's object."""
    owners = {name: pkg for pkg, names in SUBPACKAGES.items() for name in names}
    owners.update(GraspObject="objects", load_object="objects")
    for name in TOP_LEVEL:
        owner = importlib.import_module(f"drake_grasp.{owners[name]}")
        assert getattr(drake_grasp, name) is getattr(owner, name), name


def test_an_unknown_name_raises_attribute_error():
    with pytest.raises(AttributeError, match="optimize_everything"):
        drake_grasp.optimize_everything  # noqa: B018
    with pytest.raises(AttributeError, match="run_pipeline"):
        drake_grasp.run_pipeline  # noqa: B018 (one level down: drake_grasp.pipeline)


def _pydrake_modules_after(code: str) -> list[str]:
    script = code + "\nimport sys\nprint(sorted(m for m in sys.modules if m.startswith('pydrake')))"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    return ast.literal_eval(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_importing_the_packages_loads_no_pydrake():
    packages = ", ".join(f"drake_grasp.{p}" for p in sorted(SUBPACKAGES))
    assert _pydrake_modules_after(f"import drake_grasp\nimport {packages}") == []


@pytest.mark.slow
def test_the_numpy_names_load_no_pydrake():
    """Grasps, quality, shapes and the position controllers are numpy/scipy only."""
    code = (
        "import drake_grasp as dg\n"
        "cube = dg.Box(0.05)\n"
        "g = dg.Grasp([dg.Contact([0.025, 0, 0], [1, 0, 0]),"
        " dg.Contact([-0.025, 0, 0], [-1, 0, 0])], 0.33, 0.2)\n"
        "dg.is_force_closure(g), dg.minimum_singular_value(g)\n"
        "dg.optimize_contact_positions(cube, [[0.025, 0.01, 0], [-0.025, -0.01, 0]])\n"
    )
    assert _pydrake_modules_after(code) == []
