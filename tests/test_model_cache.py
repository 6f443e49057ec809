"""The model cache (drake_grasp.objects.model_cache): content keys, verification of entries,
a private folder, DRAKE_GRASP_CACHE; workers that read the parent's entry instead of running
CoACD; XML-escaped names in the generated SDF."""

from __future__ import annotations

import json
import os
import stat
import tempfile
from pathlib import Path

import h5py
import numpy as np
import pytest

from drake_grasp.errors import GraspInputError, ModelCacheError
from drake_grasp.geometry import decomposition
from drake_grasp.model_io.packages import resolve_url
from drake_grasp.model_io.sdf import read_sdf
from drake_grasp.objects import model_cache
from drake_grasp.objects.from_mesh import load_mesh_object, model_key, pieces_key
from drake_grasp.trials import grasp_object

BOX = (0.05, 0.06, 0.1)


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv(model_cache.CACHE_ENV, str(folder))
    return folder


def _box(folder: Path, size=BOX, name="block.stl") -> Path:
    import trimesh

    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    trimesh.creation.box(size).export(path)
    return path


def _l_shape(folder: Path) -> Path:
    """An L-shaped block (0.06 m square, 0.03 m notch, 0.04 m tall): "auto" decomposes it."""
    import trimesh

    a, b, h = 0.06, 0.03, 0.04
    outline = np.array([[0, 0], [a, 0], [a, b], [b, b], [b, a], [0, a]], dtype=float)
    triangles = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 5], [3, 4, 5]])
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "l_block.stl"
    trimesh.creation.extrude_triangulation(outline, triangles, h).export(path)
    return path


def _collision_extent(obj) -> np.ndarray:
    """The extent (x, y, z) of the union of the simulated collision pieces, read back from
    the files the generated SDF names."""
    import trimesh

    sdf = resolve_url(obj.model_url)
    points = [
        trimesh.load(sdf.parent / g.uri, force="mesh").vertices
        for g in read_sdf(obj.model_url).link(obj.body_name).collisions
    ]
    return np.ptp(np.vstack(points), axis=0)


# ----------------------------------------------------------------------------- keys


def test_the_key_is_the_content_scale_and_settings_not_the_path(tmp_path, monkeypatch):
    first = _box(tmp_path / "a")
    copy = _box(tmp_path / "b")  # the same bytes elsewhere: the same content
    other = _box(tmp_path / "c", size=(0.05, 0.06, 0.11))
    key = pieces_key(first, 1.0, "auto")
    assert pieces_key(copy, 1.0, "auto") == key
    assert pieces_key(other, 1.0, "auto") != key
    assert pieces_key(first, 0.5, "auto") != key
    assert pieces_key(first, 1.0, "hull") != key
    monkeypatch.setattr(decomposition, "CONCAVITY_THRESHOLD", 0.04)
    assert pieces_key(first, 1.0, "auto") != key
    monkeypatch.undo()
    monkeypatch.setattr(decomposition, "COACD_OPTIONS", {"seed": 1})
    assert pieces_key(first, 1.0, "auto") != key
    monkeypatch.undo()
    assert pieces_key(first, 1.0, "auto") == key
    inertia = np.diag([1e-4, 2e-4, 3e-4])
    model = model_key(key, "block", 0.3, inertia, 0.5)
    assert model != model_key(key, "block", 0.31, inertia, 0.5)
    assert model != model_key(key, "block", 0.3, inertia, 0.6)
    assert model != model_key(key, "other", 0.3, inertia, 0.5)
    assert model != model_key(pieces_key(other, 1.0, "auto"), "block", 0.3, inertia, 0.5)


def test_a_gltf_key_covers_its_external_buffer(tmp_path):
    import trimesh

    folder = tmp_path / "g"
    folder.mkdir()
    trimesh.creation.box(BOX).export(folder / "box.gltf")
    document = json.loads((folder / "box.gltf").read_text())
    buffer = folder / document["buffers"][0]["uri"]
    assert buffer.is_file()
    key = pieces_key(folder / "box.gltf", 1.0, "auto")
    data = bytearray(buffer.read_bytes())
    data[0] ^= 1
    buffer.write_bytes(bytes(data))
    assert pieces_key(folder / "box.gltf", 1.0, "auto") != key


# ----------------------------------------------------------------------------- entries


def test_an_entry_is_written_once_and_reused(cache, tmp_path):
    path = _box(tmp_path / "m")
    first = load_mesh_object(str(path), mass=0.3)
    sdf = resolve_url(first.model_url)
    assert sdf.parent.parent == cache and sdf.parent.name.startswith("model-")
    stamp = os.stat(sdf).st_mtime_ns
    second = load_mesh_object(str(path), mass=0.3)
    assert second.model_url == first.model_url and os.stat(sdf).st_mtime_ns == stamp
    manifest = json.loads((sdf.parent / model_cache.MANIFEST).read_text())
    assert manifest["key"] == sdf.parent.name.removeprefix("model-")
    assert set(manifest["files"]) == {"mesh.obj", "model.sdf", "piece_0.obj"}
    np.testing.assert_allclose(_collision_extent(first), BOX, atol=1e-12)
    # another mass: another model, the same pieces entry
    heavier = load_mesh_object(str(path), mass=0.4)
    assert heavier.model_url != first.model_url
    assert len(list(cache.glob("pieces-*"))) == 1 and len(list(cache.glob("model-*"))) == 2
    assert not [p for p in cache.iterdir() if p.name.startswith(".")]  # no temporary left


def _tamper_piece(folder: Path):
    import trimesh

    (folder / "piece_0.obj").write_text(
        trimesh.creation.box([1.0, 1.0, 1.0]).export(file_type="obj")
    )


def _tamper_manifest_key(folder: Path):
    """A planted entry with a self-consistent manifest for another key."""
    _tamper_piece(folder)
    manifest = json.loads((folder / model_cache.MANIFEST).read_text())
    manifest["files"]["piece_0.obj"] = model_cache.file_digest(folder / "piece_0.obj")
    manifest["key"] = "0" * 64
    (folder / model_cache.MANIFEST).write_text(json.dumps(manifest))


def _plant_link(folder: Path):
    target = folder.parent / "elsewhere.obj"
    (folder / "piece_0.obj").rename(target)
    (folder / "piece_0.obj").symlink_to(target)


def _plant_extra(folder: Path):
    (folder / "piece_1.obj").write_text("v 0 0 0\n")


def _remove_manifest(folder: Path):
    (folder / model_cache.MANIFEST).unlink()


def _garbage_manifest(folder: Path):
    (folder / model_cache.MANIFEST).write_text("[1, 2")


@pytest.mark.parametrize(
    "tamper",
    [
        _tamper_piece,
        _tamper_manifest_key,
        _plant_link,
        _plant_extra,
        _remove_manifest,
        _garbage_manifest,
    ],
)
def test_a_tampered_or_planted_entry_is_not_used_but_rebuilt(cache, tmp_path, tamper):
    path = _box(tmp_path / "m")
    first = load_mesh_object(str(path), mass=0.3)
    folder = resolve_url(first.model_url).parent
    tamper(folder)
    again = load_mesh_object(str(path), mass=0.3)
    assert again.model_url == first.model_url  # the same key, rebuilt in place
    np.testing.assert_allclose(_collision_extent(again), BOX, atol=1e-12)
    assert model_cache.verified_manifest(folder, "model", folder.name[6:]) is not None


def test_a_planted_pieces_entry_is_rebuilt_from_the_mesh(cache, tmp_path):
    """A bad pieces entry planted under the key the mesh will have, before it is first
    loaded: the model is built from the real mesh, not from the planted pieces."""
    path = _box(tmp_path / "m")
    key = pieces_key(path, 1.0, "auto")
    planted = cache / f"pieces-{key}"
    planted.mkdir(parents=True)
    big = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    np.savez(planted / "pieces.npz", vertices_0=big, faces_0=np.zeros((1, 3), int))
    (planted / model_cache.MANIFEST).write_text(
        json.dumps({"format": model_cache.FORMAT_VERSION, "kind": "pieces", "key": key})
    )
    obj = load_mesh_object(str(path), mass=0.3)
    np.testing.assert_allclose(_collision_extent(obj), BOX, atol=1e-12)
    assert model_cache.find_entry("pieces", key) is not None


# ----------------------------------------------------------------------------- the folder


def test_the_cache_folder_is_created_private_where_drake_grasp_cache_says(tmp_path, monkeypatch):
    chosen = tmp_path / "deep" / "cache"
    monkeypatch.setenv(model_cache.CACHE_ENV, str(chosen))
    assert model_cache.cache_root() == chosen
    assert stat.S_IMODE(os.stat(chosen).st_mode) == 0o700
    obj = load_mesh_object(str(_box(tmp_path / "m")), mass=0.3)
    assert resolve_url(obj.model_url).is_relative_to(chosen)


def test_the_default_folder_is_under_xdg_cache_home_else_a_private_temp_folder(
    tmp_path, monkeypatch
):
    monkeypatch.delenv(model_cache.CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert model_cache.cache_root() == tmp_path / "xdg" / "drake_grasp"
    assert stat.S_IMODE(os.stat(tmp_path / "xdg" / "drake_grasp").st_mode) == 0o700
    (tmp_path / "file").write_text("not a folder")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "file"))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    fallback = tmp_path / "tmp" / f"drake_grasp-{os.geteuid()}"
    assert model_cache.cache_root() == fallback
    assert stat.S_IMODE(os.stat(fallback).st_mode) == 0o700


def test_a_folder_others_can_write_or_a_link_is_refused(tmp_path, monkeypatch):
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o777)
    monkeypatch.setenv(model_cache.CACHE_ENV, str(shared))
    with pytest.raises(ModelCacheError, match="writable by others"):
        model_cache.cache_root()
    with pytest.raises(GraspInputError, match="writable by others"):  # the CLI's exit 2
        load_mesh_object(str(_box(tmp_path / "m")), mass=0.3)
    os.chmod(shared, 0o775)
    with pytest.raises(ModelCacheError, match="writable by others"):
        model_cache.cache_root()
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "m")
    monkeypatch.setenv(model_cache.CACHE_ENV, str(link))
    with pytest.raises(ModelCacheError, match="not a directory"):
        model_cache.cache_root()


@pytest.mark.skipif(os.geteuid() != 0, reason="giving a folder to another user needs root")
def test_a_folder_of_another_user_is_refused(tmp_path, monkeypatch):
    theirs = tmp_path / "theirs"
    theirs.mkdir(mode=0o755)
    os.chown(theirs, 65534, 65534)
    monkeypatch.setenv(model_cache.CACHE_ENV, str(theirs))
    with pytest.raises(ModelCacheError, match="belongs to uid 65534"):
        model_cache.cache_root()


def test_concurrent_writers_of_one_entry_keep_one_valid_copy(cache):
    files = {"a.txt": b"one"}
    first = model_cache.store_entry("test", "k" * 64, files, {"n": 1})
    second = model_cache.store_entry("test", "k" * 64, files, {"n": 1})  # lost the race
    assert first == second and model_cache.find_entry("test", "k" * 64)[1] == {"n": 1}
    assert [p.name for p in cache.iterdir()] == [first.name]


# ----------------------------------------------------------------------------- XML


def test_a_mesh_name_with_xml_characters_parses_and_simulates(cache, tmp_path):
    """Issue 27 item 9: ``a-->b<c>&d.obj`` (it closes a comment, opens a tag, starts an
    entity) gives a well-formed SDF that Drake parses and simulates."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    path = _box(tmp_path / "m", size=(0.05, 0.05, 0.05), name="a-->b<c>&d.obj")
    obj = load_mesh_object(str(path), mass=0.3)
    assert obj.name == "a-->b<c>&d"
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.001)
    Parser(plant).AddModels(url=obj.model_url)
    plant.Finalize()
    body = plant.GetBodyByName(obj.body_name)
    assert body.default_mass() == pytest.approx(0.3)
    assert read_sdf(obj.model_url).link(obj.body_name).mass == pytest.approx(0.3)


@pytest.mark.slow
def test_a_mesh_name_with_xml_characters_is_grasped(cache, tmp_path):
    from drake_grasp import GraspTrial, run_grasp_trial

    path = _box(tmp_path / "m", size=(0.05, 0.05, 0.05), name="a-->b<c>&d.obj")
    result = run_grasp_trial(GraspTrial(object=str(path), mass=0.3, hand="parallel_jaw"))
    assert result.status == "ok" and result.held


def test_the_sdf_writer_escapes_every_name():
    from drake_grasp.model_io.sdf_writer import mesh_model_sdf

    text = mesh_model_sdf("x", 1.0, np.eye(3), 0.5, 'a-->"b"<c>&d.obj', ["p<1>&.obj"])
    import xml.etree.ElementTree as ET

    root = ET.fromstring(text.replace("drake:", "drake_"))
    assert root.find("model/link/visual/geometry/mesh/uri").text == 'a-->"b"<c>&d.obj'
    assert root.find("model/link/collision/geometry/mesh/uri").text == "p<1>&.obj"


# ----------------------------------------------------------------------------- workers


def object_only_work(task, _options, _replay_dir) -> dict:
    """The worker's object resolution of a label grasp (label_one's
    ``trial.grasp_object(hand, rest_opening)``) with CoACD counted, and no simulation."""
    from drake_grasp.field.label_task import task_preset, trial_for

    calls = []
    original = decomposition._coacd_pieces

    def counted(mesh):
        calls.append(1)
        return original(mesh)

    decomposition._coacd_pieces = counted
    try:
        obj = grasp_object(trial_for(task, task_preset(task), task.squeeze))
    finally:
        decomposition._coacd_pieces = original
    return {
        "grasp_id": task.grasp_id,
        "status": "test: object only",
        "coacd_calls": len(calls),
        "collision_from": obj.collision_from,
        "model_url": obj.model_url,
        "pid": os.getpid(),
    }


@pytest.mark.slow
def test_workers_read_the_parents_entry_and_never_run_coacd(cache, tmp_path, monkeypatch):
    from drake_grasp.field import read_grasps
    from drake_grasp.field.label import LabelOptions, label_grasps

    mesh = _l_shape(tmp_path / "meshes")
    path = tmp_path / "l.h5"
    with h5py.File(path, "w") as h5:
        h5["grasps/transforms"] = np.tile(np.eye(4), (4, 1, 1))
        h5["grasps/qualities/flex/object_in_gripper"] = [1, 0, 1, 0]
        h5["object/file"] = np.bytes_(str(mesh.relative_to(tmp_path)))
        h5["object/scale"] = 1.0
        h5["object/mass"] = 0.2
    parent_calls = []
    original = decomposition._coacd_pieces
    monkeypatch.setattr(
        decomposition, "_coacd_pieces", lambda m: parent_calls.append(1) or original(m)
    )
    options = LabelOptions(hand="parallel_jaw", workers=2)
    rows = label_grasps(read_grasps(path), options, work=object_only_work)
    assert len(parent_calls) == 1  # the parent resolved the object once
    assert len(rows) == 4 and {r["pid"] for r in rows} - {os.getpid()} == {r["pid"] for r in rows}
    assert [r["coacd_calls"] for r in rows] == [0, 0, 0, 0]
    assert {r["collision_from"] for r in rows} == {"convex_decomposition"}
    assert len({r["model_url"] for r in rows}) == 1
    assert resolve_url(rows[0]["model_url"]).is_relative_to(cache)
