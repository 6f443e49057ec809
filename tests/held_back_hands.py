"""The held-back gripper (tests/held_back/urdf_jaw.yaml, its README) and what the CLI tests
run it with: an entry-point plug-in made from its model in Python, and an ACRONYM-layout grasp
file on a generated box mesh.

The plug-in is a distribution ``held_back_plugin`` as pip would install it: a module and a
``*.dist-info`` folder with ``entry_points.txt`` in a folder that a subprocess gets on its
PYTHONPATH, so that ``importlib.metadata`` finds it in the CLI and in every worker the CLI
spawns (process workers and Ray actors inherit the environment). Its entry point's name,
``held_back_jaw``, differs from the hand's own name, ``urdf_jaw_py``: a worker that resolved
the hand by its name instead of the spec it was given would fail.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HELD_BACK = ROOT / "tests" / "held_back" / "urdf_jaw.yaml"
HELD_BACK_MODEL = HELD_BACK.with_suffix(".urdf")
PLUGIN_NAME = "held_back_jaw"
PLUGIN_HAND_NAME = "urdf_jaw_py"


def write_plugin(folder: Path) -> str:
    """Install the plug-in distribution into ``folder`` (module docstring); its folder."""
    (folder / "held_back_plugin.py").write_text(
        textwrap.dedent(f"""
        from drake_grasp.hands.description import FingerDescription, HandDescription, describe


        def make():
            return describe(
                HandDescription(
                    name={PLUGIN_HAND_NAME!r},
                    model={str(HELD_BACK_MODEL)!r},
                    base_body="gripper_base",
                    fingers=[
                        FingerDescription(joint="left_jaw_joint", pads="pad_[0-9]", label="left"),
                        FingerDescription(joint="right_jaw_joint", pads="pad_[0-9]", label="right"),
                    ],
                )
            )
        """)
    )
    info = folder / "held_back_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: held_back_plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        f"[drake_grasp.hands]\n{PLUGIN_NAME} = held_back_plugin:make\n"
    )
    return str(folder)


def write_box_grasps(folder: Path) -> Path:
    """An ACRONYM-layout h5 of two Panda grasps on a 4 x 5 x 6 cm box mesh (0.2 kg): the
    pads' centre (0.10365 m along A_z) at the box's centre, approaching along +z, closing
    along x (4 cm) and, turned 90 degrees about the approach, along y (5 cm)."""
    import h5py
    import numpy as np
    import trimesh

    (folder / "meshes").mkdir(exist_ok=True)
    trimesh.creation.box([0.04, 0.05, 0.06]).export(str(folder / "meshes" / "box.obj"))
    poses = np.tile(np.eye(4), (2, 1, 1))
    poses[:, 2, 3] = -0.10365
    poses[1, :3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    path = folder / "box.h5"
    with h5py.File(path, "w") as h5:
        h5["grasps/transforms"] = poses
        h5["grasps/qualities/flex/object_in_gripper"] = [1, 1]
        h5["object/file"] = np.bytes_("meshes/box.obj")
        h5["object/scale"] = 1.0
        h5["object/mass"] = 0.2
    return path


def write_box_graspgen(folder: Path) -> Path:
    """The same two grasps as :func:`write_box_grasps` in GraspGen's JSON layout (its Franka
    base-link frame: the pads' centre 0.10527314 m along its z, ``hands/panda.py``
    GRASPGEN_DEPTH), next to the same mesh (written by :func:`write_box_grasps`)."""
    import json

    import numpy as np

    poses = np.tile(np.eye(4), (2, 1, 1))
    poses[:, 2, 3] = -0.10527314
    poses[1, :3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    path = folder / "box.json"
    grasps = {"transforms": poses.tolist(), "object_in_gripper": [True, True]}
    path.write_text(
        json.dumps({"object": {"file": "meshes/box.obj", "scale": 1.0}, "grasps": grasps})
    )
    return path


def run_cli(args, cwd: Path, pythonpath: str = "", timeout: float = 900):
    """``python -m drake_grasp.cli ARGS`` in ``cwd`` with ``pythonpath`` before the repo."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (pythonpath, str(ROOT)) if p)
    command = [sys.executable, "-m", "drake_grasp.cli", *args]
    return subprocess.run(
        command, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )


BOX_PAD = (
    '<collision name="pad_0"><origin xyz="0.0015 0 0.124"/>'
    '<geometry><box size="0.003 0.022 0.038"/></geometry>{props}</collision>'
)
HYDROELASTIC = (
    "<drake:proximity_properties><drake:compliant_hydroelastic/>"
    '<drake:hydroelastic_modulus value="3e6"/><drake:hunt_crossley_dissipation value="20"/>'
    '<drake:relaxation_time value="0.002"/></drake:proximity_properties>'
)


def write_box_pad_jaw(folder: Path, props: tuple[str, str] = (HYDROELASTIC, HYDROELASTIC)) -> str:
    """The held-back gripper with one 3 x 22 x 38 mm box pad per finger in place of its six
    spheres (the same place: centred at z = 0.124 m, its face in the closing plane), each
    finger's box with the proximity properties ``props[i]`` (default: compliant hydroelastic,
    the Panda's rubber modulus 3e6 Pa); its description's path."""
    import re

    lines, finger = [], -1
    for line in HELD_BACK_MODEL.read_text().splitlines():
        if '<link name="' in line and "_jaw" in line:
            finger += 1
        if 'name="pad_0"' in line:
            lines.append("    " + BOX_PAD.format(props=props[finger]))
        elif not re.search(r'name="pad_[1-5]"', line):
            lines.append(line)
    (folder / "urdf_jaw.urdf").write_text("\n".join(lines) + "\n")
    (folder / "urdf_jaw.yaml").write_text(HELD_BACK.read_text())
    return str(folder / "urdf_jaw.yaml")
