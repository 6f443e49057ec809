"""The audit's reproducers (issue "Closed to strangers, honest at the edges", items 2-8, and
Drake's model package online): models and inputs that must be refused with GraspInputError
(the CLI: exit 2 and one line) before any grasp, and the limits that must be the same
everywhere."""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys
import tarfile
import time

import numpy as np
import pytest
from audit_reproducers import (
    INERTIA,
    XML_ATTACKS,
    binary_stl,
    box_sdf,
    constant_policy,
    moments,
    outcome,
    reproducers,
)

from drake_grasp import Contact, Grasp, load_object
from drake_grasp._validation import MAX_FRICTION
from drake_grasp.cli import main
from drake_grasp.errors import GraspInputError
from drake_grasp.model_io.packages import resolve_url
from drake_grasp.model_io.sdf import read_sdf
from drake_grasp.trials import validated


def write(tmp_path, text: str, name: str = "box.sdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def run_exit(capsys, object_path, *extra) -> tuple[int, list[str]]:
    """``drake-grasp run --object PATH`` (no simulation, one grasp): exit code, stderr lines."""
    out = object_path.parent / "out" if hasattr(object_path, "parent") else "out"
    args = ["run", "--object", str(object_path), "--grasps", "1", "--no-simulation"]
    code = main([*args, "--out", str(out), *extra])
    return code, capsys.readouterr().err.strip().splitlines()


@pytest.mark.slow
def test_every_reproducer_is_a_typed_error(tmp_path):
    """The list benchmarks/studies/input_audit.py reports: all GraspInputError."""
    cases = reproducers(tmp_path)
    outcomes = {what: outcome(thunk) for _, what, thunk in cases}
    assert len(cases) >= 30 and set(outcomes.values()) == {"typed"}, outcomes


def test_the_base_model_loads(tmp_path):
    """The reproducers below change one thing of a model that loads."""
    obj = load_object(str(write(tmp_path, box_sdf())))
    assert (obj.mass, obj.friction) == (0.5, 0.5)
    np.testing.assert_allclose(np.diag(obj.inertia), [2e-4] * 3)


# ----------------------------------------------------------------------------- 2: packages


@pytest.fixture
def package(tmp_path, monkeypatch):
    """A drake_models package in tmp_path/pkg (DRAKE_MODELS_PATH) and a model outside it."""
    root = tmp_path / "pkg"
    root.mkdir()
    (root / "package.xml").write_text("<package><name>drake_models</name></package>")
    write(root, box_sdf(), "inside.sdf")
    write(tmp_path, box_sdf(), "outside.sdf")
    monkeypatch.setenv("DRAKE_MODELS_PATH", str(root))
    return root


def test_package_urls_resolve_inside_the_package_or_are_refused(package, tmp_path):
    assert resolve_url("package://drake_models/inside.sdf") == package / "inside.sdf"
    outside = tmp_path / "outside.sdf"
    (package / "link.sdf").symlink_to(outside)
    for url in (
        "package://drake_models/../outside.sdf",
        "package://drake_models/sub/../../outside.sdf",
        f"package://drake_models/{outside}",  # package://drake_models//tmp/.../outside.sdf
        "package://drake_models/link.sdf",  # a symbolic link out of the package
    ):
        with pytest.raises(GraspInputError, match=r"inside its package|leads outside"):
            load_object(url)


@pytest.mark.parametrize("attack", sorted(XML_ATTACKS))
def test_models_with_a_dtd_or_entities_are_refused(tmp_path, attack):
    path = write(tmp_path, XML_ATTACKS[attack])
    start = time.monotonic()
    with pytest.raises(GraspInputError, match="DTD or entity"):
        read_sdf(path)
    assert time.monotonic() - start < 1.0  # refused, not expanded
    urdf = (
        '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY m "1">]>\n<robot name="r">'
        '<link name="a"><inertial><mass value="&m;"/></inertial></link></robot>'
    )
    with pytest.raises(GraspInputError, match="URDF file with a DTD"):
        read_sdf(write(tmp_path, urdf, "r.urdf"))


def test_predefined_and_character_references_are_still_read(tmp_path):
    text = box_sdf().replace('name="box">\n    <link', 'name="box">\n    <!-- a &amp; b -->\n<link')
    text = text.replace("<mass>0.5</mass>", "<mass>&#48;.5</mass>")
    assert load_object(str(write(tmp_path, text))).mass == 0.5


# ----------------------------------------------------------------------------- 3: numbers


MU = "<drake:mu_dynamic>"


@pytest.mark.parametrize(
    "change, named",
    [
        ({"mass": "heavy"}, "<mass>"),
        ({"inertia": INERTIA.replace("<ixx>2e-4", "<ixx>two")}, "<ixx>"),
        ({"mu": "slippery"}, "<drake:mu_dynamic>"),
        ({"mu": "nan"}, "<drake:mu_dynamic>"),  # not the default 0.5
        # the value Drake does not use is checked too
        ({"mu": "0.5</drake:mu_dynamic><drake:mu_static>nan</drake:mu_static>" + MU}, "static"),
        ({"mass": "inf"}, "<mass>"),
        ({"size": "0.05 x 0.05"}, "box size"),
    ],
)
def test_non_numeric_model_values_are_typed_errors_and_exit_2(tmp_path, capsys, change, named):
    path = write(tmp_path, box_sdf(**change))
    with pytest.raises(GraspInputError, match=named.replace("+", r"\+")):
        load_object(str(path))
    code, lines = run_exit(capsys, path)
    assert code == 2 and len(lines) == 1 and named in lines[0], lines


def test_urdf_non_numeric_mass_is_a_typed_error(tmp_path):
    urdf = '<robot name="r"><link name="a"><inertial><mass value="x"/></inertial></link></robot>'
    with pytest.raises(GraspInputError, match="mass: value: 'x' is not a number"):
        read_sdf(write(tmp_path, urdf, "r.urdf"))


def test_a_5000_character_path_is_a_typed_error_and_exit_2(tmp_path, capsys):
    for length in (5000, 3000):  # over PATH_MAX; under it but a name longer than NAME_MAX
        path = tmp_path / ("a" * length + ".sdf")
        with pytest.raises(GraspInputError, match="characters"):
            load_object(str(path))
        for flag, suffix in (("--object", ".sdf"), ("--policy", ".onnx"), ("--contacts", ".csv")):
            long = str(path.with_suffix(suffix))
            code = main(["run", flag, long, "--no-simulation", "--out", str(tmp_path / "o")])
            lines = capsys.readouterr().err.strip().splitlines()
            assert code == 2 and len(lines) == 1 and len(lines[0]) < 400, (flag, lines)


# ----------------------------------------------------------------------------- 4: physics


@pytest.mark.parametrize(
    "change, reason",
    [
        ({"inertia": moments(-2e-4, 2e-4, 2e-4)}, "physically valid inertia"),
        # 1e-4 + 1e-4 < 1e-3: no body has these principal moments (triangle inequality)
        ({"inertia": moments(1e-3, 1e-4, 1e-4)}, "physically valid inertia"),
        ({"inertia": moments(0, 0, 0)}, "physically valid inertia"),
        ({"size": "0.05 -0.05 0.05"}, "every size must be a finite number > 0"),
        ({"size": "0.05 0 0.05"}, "every size must be a finite number > 0"),
        ({"mass": "1e30"}, "mass must be between"),
        ({"mass": "-1"}, "mass must be between"),
        ({"mu": "-0.3"}, "must be >= 0"),
        ({"mu": "1e9"}, "at most 1e\\+06"),
        ({"size": "5e-6 5e-6 5e-6", "inertia": moments(1e-12, 1e-12, 1e-12)}, "less than"),
    ],
)
def test_physics_that_cannot_exist_is_refused_before_any_grasp(tmp_path, capsys, change, reason):
    path = write(tmp_path, box_sdf(**change))
    with pytest.raises(GraspInputError, match=reason):
        load_object(str(path))
    code, lines = run_exit(capsys, path)
    assert code == 2 and len(lines) == 1, lines
    assert not (tmp_path / "out" / "journal.jsonl").exists()  # no grasp ran


def test_triangle_inequality_matches_drake_and_a_hand_check():
    """Inertias of a solid box (b^2 + c^2) m / 12 obey it; the audit's (1e-3, 1e-4, 1e-4)
    does not, by hand: 1e-4 + 1e-4 < 1e-3."""
    from drake_grasp.model_io.facts import check_inertia

    m, (a, b, c) = 0.5, (0.05, 0.1, 0.2)
    box = np.diag([(b * b + c * c), (a * a + c * c), (a * a + b * b)]) * m / 12
    np.testing.assert_array_equal(check_inertia(box, "box"), box)
    with pytest.raises(GraspInputError, match="physically valid"):
        check_inertia(np.diag([1e-3, 1e-4, 1e-4]), "audit")


def test_a_5_micrometre_mesh_is_refused(tmp_path):
    import trimesh

    path = tmp_path / "speck.stl"
    trimesh.creation.box(extents=(0.05, 0.05, 0.05)).export(str(path))
    with pytest.raises(GraspInputError, match=r"less than 0\.001 m"):
        load_object(str(path), mass=0.1, scale=1e-4)  # 5 um across


# ----------------------------------------------------------------------------- 5: policies


@pytest.mark.slow
@pytest.mark.parametrize(
    "bias, dtype, match",
    [
        ([math.inf, 0, 0, 0], "float", "action entry inf"),
        ([0, 0, 0, 1e30], "float", "action entry 1.0000000150474662e\\+30"),
        ([0, math.nan, 0, 0], "float", "action entry nan"),
        ([0, 0, 0, 0], "int64", "tensor\\(int64\\)"),
    ],
)
def test_broken_policy_outputs_are_errors_naming_the_policy(tmp_path, bias, dtype, match):
    from drake_grasp.initial.policy import policy_initial_poses

    path = constant_policy(tmp_path / "broken.onnx", bias, dtype)
    with pytest.raises(GraspInputError, match=match) as error:
        policy_initial_poses(str(path), 3)
    assert str(path) in str(error.value)


@pytest.mark.slow
def test_clipped_policy_actions_are_counted_per_row(tmp_path):
    from drake_grasp.initial.policy import policy_initial_poses
    from drake_grasp.pipeline.config import PipelineConfig
    from drake_grasp.pipeline.run import run_pipeline

    path = constant_policy(tmp_path / "over.onnx", [1.5, 0.0, -3.0, 0.5])
    poses = policy_initial_poses(str(path), 3)
    assert [p.policy_clipped for p in poses] == [2, 2, 2]
    inside = constant_policy(tmp_path / "inside.onnx", [0.5, 0.0, -1.0, 0.5])
    assert [p.policy_clipped for p in policy_initial_poses(str(inside), 2)] == [0, 0]
    run = {"grasps": 2, "simulate": False, "out": str(tmp_path / "o")}
    config = PipelineConfig.from_mapping({"run": run, "source": {"policy": str(path)}})
    results = run_pipeline(config)
    assert list(results["policy_clipped"]) == [2, 2]


# ----------------------------------------------------------------------------- 6: configs


def test_yaml_types_are_checked_and_exit_2(tmp_path, capsys):
    for text, named in (
        ("disturbance: 5\n", "disturbance must be a mapping of Disturbance fields"),
        ("disturbance: {force: 5}\n", "disturbance.force must be a list of numbers"),
        ("initial_gripper_pose: [0, 0, a, 0]\n", "initial_gripper_pose[2] must be a number"),
        ("use_force_controller: 1\n", "use_force_controller must be true or false"),
        ("- 1\n", "must be a mapping of GraspTrial fields"),
    ):
        path = tmp_path / "trial.yaml"
        path.write_text(text)
        code = main(["trial", "--config", str(path), "--out", str(tmp_path / "t")])
        lines = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and named in lines[0], (text, lines)


def test_python_values_of_the_wrong_type_are_typed_errors():
    from drake_grasp.sim.trial import GraspTrial

    with pytest.raises(GraspInputError, match="disturbance must be a Disturbance, got 5"):
        validated(GraspTrial(disturbance=5))


def test_the_number_of_simulated_steps_is_capped(tmp_path, capsys):
    from drake_grasp.sim.trial import GraspTrial
    from drake_grasp.sim.trial_types import MAX_STEPS

    trial = GraspTrial(hold_duration=1e9, time_step=1e-9)
    with pytest.raises(GraspInputError, match=r"hold_duration 1e\+09 s.*time_step 1e-09 s"):
        validated(trial)
    # (0.3 + 0.4 + 2 + 1e9) s / 1e-9 s = 1.0000000027e18 steps: allowed by a larger cap
    GraspTrial(hold_duration=1e9, time_step=1e-9, max_steps=2 * 10**18).check_step_budget()
    # the default trial: 4.7 s at 1 ms (and 20 ms logs): 4,700 steps, far below the cap
    assert 4.7 / 1e-3 < MAX_STEPS
    GraspTrial().check_step_budget()
    path = tmp_path / "long.yaml"
    path.write_text("hold_duration: 1e9\ntime_step: 1e-9\n")
    code = main(["trial", "--config", str(path), "--out", str(tmp_path / "t")])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "max_steps 10,000,000" in lines[0], lines
    from drake_grasp.pipeline.config import PipelineConfig

    with pytest.raises(GraspInputError, match=r"hold_duration 1e\+09"):
        PipelineConfig.from_mapping(
            {"run": {"simulate": False, "out": None}, "trial": {"hold_duration": 1e9}}
        )


# ----------------------------------------------------------------------------- 7: meshes


def test_meshes_over_the_triangle_cap_are_refused(tmp_path, monkeypatch):
    import trimesh

    from drake_grasp.geometry.mesh_files import MAX_TRIANGLES, read_mesh_file

    path = binary_stl(tmp_path / "big.stl", MAX_TRIANGLES + 1)
    # Refused from the STL header, before any mesh is loaded (1.3 M triangles took 97 s).
    with monkeypatch.context() as patch:
        for name in ("load", "load_mesh"):
            patch.setattr(trimesh, name, lambda *a, **k: pytest.fail("the mesh was loaded"))
        with pytest.raises(GraspInputError, match="200,001 triangles, more than 200,000"):
            load_object(str(path), mass=1.0)
    # formats without a declared count are refused after reading (a small cap here)
    import trimesh

    obj = tmp_path / "ico.obj"
    trimesh.creation.icosphere(subdivisions=1).export(str(obj))  # 80 triangles
    assert len(read_mesh_file(obj, max_triangles=80)[1]) == 80
    with pytest.raises(GraspInputError, match="80 triangles, more than 79"):
        read_mesh_file(obj, max_triangles=79)


# ----------------------------------------------------------------------------- 8: limits


def test_limits_are_the_same_everywhere():
    contacts = [Contact([0, 0.025, 0], [0, 1, 0]), Contact([0, -0.025, 0], [0, -1, 0])]
    assert Grasp(contacts, MAX_FRICTION).friction == load_object("cube", friction=1e6).friction
    above = MAX_FRICTION * (1 + 1e-9)
    with pytest.raises(GraspInputError, match="at most 1e\\+06"):
        Grasp(contacts, above)
    with pytest.raises(GraspInputError, match="at most 1e\\+06"):
        load_object("cube", friction=above)
    with pytest.raises(GraspInputError, match="mass must be a number, got True"):
        load_object("cube", mass=True)
    with pytest.raises(GraspInputError, match="must be a number, got True"):
        load_object("cube", friction=True)


def test_two_finger_bound_is_finite_or_a_typed_error():
    cube = load_object("cube")
    assert cube.two_finger_bound() == pytest.approx(2.0 * 9.81 / 0.66)  # thesis 4.2: 29.73 N
    with pytest.raises(GraspInputError, match="overflows"):
        load_object("cube", friction=5e-324).two_finger_bound()
    with pytest.raises(GraspInputError, match="gravity"):
        cube.two_finger_bound(gravity=math.inf)


# ------------------------------------------------------------- Drake's model package online


@pytest.mark.slow
def test_without_drake_models_path_drake_is_asked_and_its_failure_explained(tmp_path):
    """DRAKE_MODELS_PATH unset, an empty cache: Drake's remote drake_models entry is consulted
    (its downloader's report is in the message: this machine is offline); one line, exit 2.
    On a connected machine the model resolves into the cache instead."""
    env = {k: v for k, v in os.environ.items() if k != "DRAKE_MODELS_PATH"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    url = "package://drake_models/ycb/003_cracker_box.sdf"
    command = [sys.executable, "-m", "drake_grasp.cli", "run", "--object", url]
    run = subprocess.run(
        [*command, "--no-simulation", "--out", str(tmp_path / "out")],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    lines = run.stderr.strip().splitlines()
    if run.returncode == 0:  # a connected machine: Drake downloaded it into the cache
        assert (tmp_path / "drake" / "package_map").is_dir()
        return
    assert run.returncode == 2 and len(lines) == 1, lines
    assert "DRAKE_MODELS_PATH is not set and Drake could not fetch it" in lines[0]
    assert "when downloading 'drake_models'" in lines[0]  # Drake's own downloader ran


def test_without_drake_models_path_the_package_resolves_through_drake(tmp_path, monkeypatch):
    """Drake's PackageMap fetches the package (here a local archive through a file:// URL, as
    it fetches the real one over the network) and the URL resolves inside what it fetched."""
    from pydrake.multibody.parsing import PackageMap

    import drake_grasp.model_io.packages as packages

    source = tmp_path / "drake_models"
    source.mkdir()
    (source / "package.xml").write_text("<package><name>drake_models</name></package>")
    write(source, box_sdf(), "thing.sdf")
    archive = tmp_path / "drake_models.tar.gz"
    with tarfile.open(archive, "w:gz") as tar:
        tar.add(source, arcname="drake_models")
    remote = PackageMap.RemoteParams()
    remote.urls = [archive.as_uri()]
    remote.sha256 = hashlib.sha256(archive.read_bytes()).hexdigest()
    remote.strip_prefix = "drake_models"

    def package_map():
        packages = PackageMap.MakeEmpty()
        packages.AddRemote("drake_models", remote)
        return packages

    monkeypatch.delenv("DRAKE_MODELS_PATH", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    (tmp_path / "cache").mkdir()
    monkeypatch.setattr(packages, "drake_package_map", package_map)
    path = resolve_url("package://drake_models/thing.sdf")
    assert path.is_relative_to(tmp_path / "cache" / "drake" / "package_map")
    assert path.read_text() == (source / "thing.sdf").read_text()
