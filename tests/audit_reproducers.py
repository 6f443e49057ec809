"""The audit's reproducers of models and inputs that must be refused (issue "Closed to
strangers, honest at the edges", items 2-8): shared by tests/test_audit_inputs.py and
benchmarks/studies/input_audit.py.

:func:`reproducers` writes the files they need into a folder and returns ``(item, what,
thunk)`` triples; :func:`outcome` runs one: ``"typed"`` (GraspInputError, what every one must
give), ``"untyped:<Type>"`` or ``"accepted"`` (a defect either way).
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.trials import validated

INERTIA = "<ixx>2e-4</ixx><iyy>2e-4</iyy><izz>2e-4</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz>"


def box_sdf(mass="0.5", inertia=INERTIA, mu="0.5", size="0.05 0.05 0.05", prolog="") -> str:
    """A one-link box model (the object of load_object) with the given texts."""
    text = textwrap.dedent(
        f"""\
        <?xml version="1.0"?>PROLOG
        <sdf version="1.9">
          <model name="box">
            <link name="box">
              <inertial><mass>{mass}</mass><inertia>{inertia}</inertia></inertial>
              <collision name="box">
                <geometry><box><size>{size}</size></box></geometry>
                <drake:proximity_properties>
                  <drake:mu_dynamic>{mu}</drake:mu_dynamic>
                </drake:proximity_properties>
              </collision>
            </link>
          </model>
        </sdf>
        """
    )
    return text.replace("PROLOG", prolog)


def moments(ixx, iyy, izz) -> str:
    """An <inertia> body with these principal moments [kg m^2]."""
    return f"<ixx>{ixx}</ixx><iyy>{iyy}</iyy><izz>{izz}</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz>"


XML_ATTACKS = {
    "internal entity": box_sdf(mass="&m;", prolog='\n<!DOCTYPE sdf [<!ENTITY m "0.5">]>'),
    "billion laughs": box_sdf(
        mass="&l9;",
        prolog="\n<!DOCTYPE sdf ["
        + '<!ENTITY l0 "ha">'
        + "".join(f'<!ENTITY l{i} "{f"&l{i - 1};" * 10}">' for i in range(1, 10))
        + "]>",
    ),
    "external entity": box_sdf(
        mass="&x;", prolog='\n<!DOCTYPE sdf [<!ENTITY x SYSTEM "file:///etc/hostname">]>'
    ),
    "bare doctype": box_sdf(prolog="\n<!DOCTYPE sdf>"),
}


def constant_policy(path, bias, dtype="float"):
    """An ONNX policy whose action is ``bias`` for every observation (MatMul by zeros, Add),
    optionally cast to int64."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    nodes = [
        helper.make_node("MatMul", ["observation", "W"], ["z"]),
        helper.make_node("Add", ["z", "b"], ["a" if dtype != "float" else "action"]),
    ]
    out_type = TensorProto.FLOAT
    if dtype == "int64":
        nodes.append(helper.make_node("Cast", ["a"], ["action"], to=TensorProto.INT64))
        out_type = TensorProto.INT64
    graph = helper.make_graph(
        nodes,
        "constant",
        [helper.make_tensor_value_info("observation", TensorProto.FLOAT, ["N", 8])],
        [helper.make_tensor_value_info("action", out_type, ["N", 4])],
        [
            numpy_helper.from_array(np.zeros((8, 4), np.float32), "W"),
            numpy_helper.from_array(np.asarray(bias, np.float32), "b"),
        ],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return path


def binary_stl(path, triangles: int):
    """A binary STL of ``triangles`` random triangles, written directly (fast)."""
    record = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attribute", "<u2")])
    data = np.zeros(triangles, dtype=record)
    data["v"] = np.random.default_rng(0).normal(size=(triangles, 3, 3)) * 0.01
    with open(path, "wb") as file:
        file.write(b"\0" * 80 + np.uint32(triangles).tobytes() + data.tobytes())
    return path


def reproducers(folder: Path) -> list[tuple[int, str, object]]:
    """(audit item, what, thunk) for every reproducer; files go into ``folder``."""
    from drake_grasp import Contact, Grasp, load_object
    from drake_grasp.initial.policy import policy_initial_poses
    from drake_grasp.model_io.sdf import read_sdf
    from drake_grasp.sim.trial import GraspTrial
    from drake_grasp.typed_config import load_yaml

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    counter = iter(range(10**6))

    def sdf(**change) -> str:
        path = folder / f"model_{next(counter)}.sdf"
        path.write_text(box_sdf(**change))
        return str(path)

    def model(**change):
        path = sdf(**change)
        return lambda: load_object(path)

    def text_file(name: str, text: str) -> Path:
        path = folder / name
        path.write_text(text)
        return path

    package = folder / "pkg"
    package.mkdir(exist_ok=True)
    (package / "package.xml").write_text("<package><name>drake_models</name></package>")
    outside = Path(sdf())
    items = [
        (2, "package://drake_models/../../../x.sdf", "package://drake_models/../" + outside.name),
        (2, "package://drake_models//abs/x.sdf", f"package://drake_models/{outside}"),
    ]
    cases: list[tuple[int, str, object]] = [
        (item, what, (lambda url=url: _with_package(package, lambda: load_object(url))))
        for item, what, url in items
    ]
    for name, attack in XML_ATTACKS.items():
        path = text_file(f"{name.replace(' ', '_')}.sdf", attack)
        cases.append((2, f"SDF with {name}", lambda path=path: read_sdf(path)))
    urdf = text_file(
        "entity.urdf",
        '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY m "1">]>\n<robot name="r">'
        '<link name="a"><inertial><mass value="&m;"/></inertial></link></robot>',
    )
    cases.append((2, "URDF with internal entity", lambda: read_sdf(urdf)))
    cases += [
        (3, "<mass>heavy</mass>", model(mass="heavy")),
        (3, "<ixx>two</ixx>", model(inertia=INERTIA.replace("<ixx>2e-4", "<ixx>two"))),
        (3, "<drake:mu_dynamic>slippery</drake:mu_dynamic>", model(mu="slippery")),
        (3, "a 5,000-character path", lambda: load_object(str(folder / ("a" * 5000 + ".sdf")))),
        (4, "negative inertia", model(inertia=moments(-2e-4, 2e-4, 2e-4))),
        (4, "inertia against the triangle inequality", model(inertia=moments(1e-3, 1e-4, 1e-4))),
        (4, "zero inertia", model(inertia=moments(0, 0, 0))),
        (4, "negative box size", model(size="0.05 -0.05 0.05")),
        (4, "1e30 kg", model(mass="1e30")),
        (4, "NaN mu (not 0.5)", model(mu="nan")),
        (
            4,
            "a 5 um model",
            model(size="5e-6 5e-6 5e-6", inertia=moments(1e-12, 1e-12, 1e-12)),
        ),
    ]
    for label, bias, dtype in (
        ("inf", [math.inf, 0, 0, 0], "float"),
        ("1e30", [0, 0, 0, 1e30], "float"),
        ("NaN", [0, math.nan, 0, 0], "float"),
        ("int64", [0, 0, 0, 0], "int64"),
    ):
        policy = constant_policy(folder / f"policy_{label}.onnx", bias, dtype)
        cases.append(
            (5, f"ONNX policy output {label}", lambda p=policy: policy_initial_poses(str(p), 2))
        )
    disturbance = text_file("disturbance.yaml", "disturbance: 5\n")
    long_trial = text_file("long.yaml", "hold_duration: 1e9\ntime_step: 1e-9\n")
    cases += [
        (6, "YAML disturbance: 5", lambda: load_yaml(disturbance, GraspTrial)),
        (
            6,
            "YAML hold_duration 1e9, time_step 1e-9",
            lambda: validated(load_yaml(long_trial, GraspTrial)),
        ),
        (6, "GraspTrial(disturbance=5)", lambda: validated(GraspTrial(disturbance=5))),
    ]
    big = binary_stl(folder / "big.stl", 200_001)
    contacts = [Contact([0, 0.025, 0], [0, 1, 0]), Contact([0, -0.025, 0], [0, -1, 0])]
    cases += [
        (7, "a 200,001-triangle STL", lambda: load_object(str(big), mass=1.0)),
        (8, "load_object(cube, mass=True)", lambda: load_object("cube", mass=True)),
        (8, "load_object(cube, friction=1e9)", lambda: load_object("cube", friction=1e9)),
        (8, "Grasp(friction=1e9)", lambda: Grasp(contacts, 1e9)),
        (
            8,
            "two_finger_bound() at friction 5e-324",
            lambda: load_object("cube", friction=5e-324).two_finger_bound(),
        ),
    ]
    return cases


def _with_package(root: Path, thunk):
    """Run ``thunk`` with DRAKE_MODELS_PATH set to ``root``."""
    import os

    previous = os.environ.get("DRAKE_MODELS_PATH")
    os.environ["DRAKE_MODELS_PATH"] = str(root)
    try:
        return thunk()
    finally:
        if previous is None:
            os.environ.pop("DRAKE_MODELS_PATH", None)
        else:
            os.environ["DRAKE_MODELS_PATH"] = previous


def outcome(thunk) -> str:
    """``"typed"``, ``"untyped:<Type>"`` or ``"accepted"`` (module docstring)."""
    try:
        thunk()
    except GraspInputError:
        return "typed"
    except Exception as exc:
        return f"untyped:{type(exc).__name__}"
    return "accepted"
