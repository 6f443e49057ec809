"""A second opinion: the same Panda grasps labelled in Drake (drake_grasp's label) and in MuJoCo.

Objects generated with trimesh (boxes of several sizes, a cylinder, an ellipsoid, an L-shaped
prism and a cup, 0.05-0.5 kg, written as OBJ meshes); grasps sampled as ACRONYM-style Panda
poses (:func:`sample_grasps`: a surface point, the closing axis along its inward normal tilted up
to 25 degrees, the approach at a random angle about the closing axis, the pad centre at the
chord's midpoint offset along the approach and sideways, kept only where the open hand clears
the object in MuJoCo: a mix of centred and marginal grasps). Each grasp is labelled

* in Drake through the public API: an ACRONYM-layout h5 per object, ``read_grasps`` and
  ``drake_grasp.field.label.label_grasps(grasps, LabelOptions(protocol=..., hand="panda",
  squeeze=...))`` (worker processes);
* in MuJoCo by ``benchmarks/crosscheck/mujoco_panda.py`` (Franka's hand from
  ``franka_description``; the same closing, lift, shake and held rule), on the same object
  description (mesh in O, mass, inertia, rest pose, convex pieces: drake_grasp's
  ``load_object``).

Reported: the agreement on ``held`` (fraction, Cohen's kappa, the confusion; a grasp Drake
refuses counts as not held), the three-way table held / dropped / refused, the motions of held
grasps, the harness's choices switched back one at a time on the same grasps (:data:`VARIANTS`)
and every disagreeing grasp with its features and class (docs/simulation.md, "Second opinion:
MuJoCo", explains the classes).

Usage: ``python benchmarks/studies/second_opinion.py [--grasps 200] [--objects 7]
[--protocol shake] [--squeeze F] [--workers 2] [--seed 0] [--heading H] [--drake-from DIR]
[--no-write]``; writes the section ``--heading`` (default ``## second opinion``) of
benchmarks/RESULTS.md, the per-grasp table and Drake's rows per object (``drake_<object>.json``,
with the drake_grasp commit that labelled them) to ``--out`` (default: a temporary folder).
``--drake-from DIR`` reuses an earlier run's Drake rows (refused unless they label the same
poses): for MuJoCo-side changes only, while Drake's physics is unchanged.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "crosscheck"))  # mujoco_panda
import mujoco_panda as mjp
from results_md import write_section

SECTION = "## second opinion"
#: (name, mass [kg], friction mu, builder): the generated objects, in the order --objects
#: takes them.
OBJECTS = (
    ("box_5cm", 0.10, 0.5, lambda tm: tm.creation.box([0.05, 0.05, 0.05])),
    ("box_flat", 0.30, 0.4, lambda tm: tm.creation.box([0.03, 0.07, 0.12])),
    ("cylinder", 0.25, 0.5, lambda tm: tm.creation.cylinder(radius=0.03, height=0.10)),
    ("ellipsoid", 0.15, 0.4, lambda tm: _ellipsoid(tm, (0.035, 0.03, 0.025))),
    ("l_prism", 0.20, 0.5, lambda tm: _l_prism(tm)),
    ("cup", 0.12, 0.5, lambda tm: _cup(tm)),
    ("box_heavy", 0.50, 0.6, lambda tm: tm.creation.box([0.06, 0.06, 0.06])),
)
#: The widest chord a grasp may close on [m]: the fingers open to 2 x 0.04 m.
MAX_WIDTH = 0.076


def _ellipsoid(tm, radii):
    mesh = tm.creation.icosphere(subdivisions=3, radius=1.0)
    mesh.apply_scale(radii)
    return mesh


def _l_prism(tm):
    """An L-shaped prism (non-convex): legs 8 x 3 cm and 3 x 6 cm in x-y, 4 cm thick; its
    hexagon is star-shaped from the inner corner, so a fan from it triangulates it."""
    outline = np.array([[0, 0], [0.08, 0], [0.08, 0.03], [0.03, 0.03], [0.03, 0.06], [0, 0.06]])
    k = len(outline)
    reflex = 3
    vertices = np.vstack(
        [np.c_[outline, np.zeros(k)], np.c_[outline, np.full(k, 0.04)]]
    )  # bottom 0..k-1, top k..2k-1
    faces = []
    for i in range(k):
        a, b = (reflex + 1 + i) % k, (reflex + 2 + i) % k
        if reflex not in (a, b):
            faces.append([reflex, b, a])  # bottom, facing -z
            faces.append([reflex + k, a + k, b + k])  # top, facing +z
    for i in range(k):
        j = (i + 1) % k
        faces.append([i, j, j + k])
        faces.append([i, j + k, i + k])
    mesh = tm.Trimesh(vertices, np.array(faces), process=True)
    mesh.fix_normals()
    return mesh


def _cup(tm):
    """A cup: outer radius 3.5 cm, 8 cm tall, 5 mm wall, 6 mm base (a surface of revolution)."""
    profile = [[0, 0], [0.035, 0], [0.035, 0.08], [0.03, 0.08], [0.03, 0.006], [0, 0.006]]
    return tm.creation.revolve(np.array(profile), sections=32)


def make_objects(folder: Path, count: int) -> list[dict]:
    """Write the first ``count`` objects as OBJ files; their names, paths, masses and mu."""
    import trimesh

    if not 1 <= count <= len(OBJECTS):
        raise SystemExit(f"--objects must be 1..{len(OBJECTS)}, got {count}")
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name, mass, mu, build in OBJECTS[:count]:
        mesh = build(trimesh)
        path = folder / f"{name}.obj"
        mesh.export(str(path))
        out.append({"name": name, "path": path, "mass": mass, "friction": mu, "mesh": mesh})
    return out


# ----------------------------------------------------------------------------- grasps


def _frame(closing: np.ndarray, approach: np.ndarray, origin: np.ndarray) -> np.ndarray:
    X = np.eye(4)
    X[:3, 0], X[:3, 2] = closing, approach
    X[:3, 1] = np.cross(approach, closing)
    X[:3, 3] = origin
    return X


def ray_hits(mesh, origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Sorted distances along the ray to every triangle it crosses (Moller-Trumbore)."""
    tri = np.asarray(mesh.triangles)
    a, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    pv = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, pv)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tv = origin - a
    u = np.einsum("ij,ij->i", tv, pv) * inv
    qv = np.cross(tv, e1)
    v = (qv @ direction) * inv
    t = np.einsum("ij,ij->i", e2, qv) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return np.unique(np.round(t[hit], 9))  # a ray through an edge hits two triangles once


def sample_grasps(mesh, scene: mjp.PandaScene, X_OM: np.ndarray, count: int, rng) -> list[dict]:
    """``count`` ACRONYM-style grasps X_MA on ``mesh`` (module docstring) whose open hand
    clears the object in ``scene`` (X_OM: the simulation frame O in the mesh frame M)."""
    import trimesh

    grasps, tries = [], 0
    while len(grasps) < count and tries < 200 * count:
        tries += 1
        points, faces = trimesh.sample.sample_surface(mesh, 1, seed=rng)
        p, n = points[0], mesh.face_normals[faces[0]]
        tilt = math.radians(25.0) * math.sqrt(rng.uniform())
        side = np.cross(n, rng.normal(size=3))
        side /= np.linalg.norm(side)
        closing = -math.cos(tilt) * n + math.sin(tilt) * side
        along = ray_hits(mesh, p - 0.3 * closing, closing)
        if len(along) < 2:
            continue
        entry, exit_ = float(along[0]), float(along[1])
        width = exit_ - entry
        if width > MAX_WIDTH or width < 0.002:
            continue
        centre = p - 0.3 * closing + closing * (entry + 0.5 * width)
        u = np.cross(closing, rng.normal(size=3))
        approach = u / np.linalg.norm(u)
        depth = rng.uniform(-0.02, 0.015)  # pad centre past (+) or short of (-) the chord
        lateral = rng.uniform(-0.01, 0.01)  # along A_y, the pads' width
        y = np.cross(approach, closing)
        tcp = centre + depth * approach + lateral * y
        X_MA = _frame(closing, approach, tcp - mjp.TCP_Z * approach)
        X_WH = scene.obj.X_WO @ X_OM @ X_MA @ np.linalg.inv(mjp.X_H_ACRONYM)
        scene.reset(X_WH)
        if scene.penetration() > 0.0:
            continue
        grasps.append(
            {"X_MA": X_MA, "width": width, "depth": depth, "lateral": lateral, "tilt": tilt}
        )
    return grasps


def write_acronym(path: Path, mesh_path: Path, poses, mass: float, friction: float) -> Path:
    """An ACRONYM-layout grasp file (NVlabs/acronym: grasps/transforms, object/*)."""
    import h5py

    with h5py.File(path, "w") as h5:
        h5["grasps/transforms"] = np.asarray(poses)
        h5["object/file"] = np.bytes_(str(mesh_path.relative_to(path.parent)))
        h5["object/scale"] = 1.0
        h5["object/mass"] = mass
        h5["object/friction"] = friction
    return path


# ----------------------------------------------------------------------------- the labels


def label_drake(h5: Path, protocol: str, squeeze: float, workers: int) -> list[dict]:
    from drake_grasp.field import read_grasps
    from drake_grasp.field.label import LabelOptions, label_grasps

    options = LabelOptions(protocol=protocol, hand="panda", squeeze=squeeze, workers=workers)
    return label_grasps(read_grasps(h5), options)


def _motion(row: dict, name: str, fallback: str) -> float:
    value = row.get(name, row.get(fallback))
    return float("nan") if value is None else float(value)


def verdict(held, status: str) -> str:
    """held / dropped; refused (deep penetration at the start); error (any other status)."""
    if status.startswith("deep penetration"):
        return "refused"
    if status != "ok":
        return "error"
    return "held" if held else "dropped"


#: A held grasp turning more than this [rad] in the protocol pivots on its pads.
PIVOT = 0.25
#: An object moving more than this [mm] during MuJoCo's closing (gravity off, the object free)
#: was pushed out of the hand by the first pad to arrive.
SQUIRT = 50.0


#: The MuJoCo harness's choices switched back one at a time (and all together: the harness
#: before this study's fixes), each run on every grasp: (column, what, MujocoSettings
#: overrides, drop rule). docs/simulation.md, "Second opinion: MuJoCo".
VARIANTS = (
    (
        "mj_previous",
        "the earlier harness: box pads, damping dropped at the touch, no armature, the "
        "object's contact at MuJoCo's defaults, drop along W_z",
        {
            "pads": "box",
            "closing_damping": "until_touch",
            "closing_armature": 0.0,
            "stiff_object": False,
        },
        "fingers_wz",
    ),
    ("mj_box_pads", "box pads (the xacro's rubber tip)", {"pads": "box"}, "sink_in_hand"),
    (
        "mj_no_armature",
        "no armature while closing",
        {"closing_armature": 0.0},
        "sink_in_hand",
    ),
    ("mj_world_z", "drop judged along W_z", {}, "fingers_wz"),
    (
        "mj_soft_object",
        "the object's contact parameters MuJoCo's defaults (mixed with the hand's)",
        {"stiff_object": False},
        "sink_in_hand",
    ),
    (
        "mj_plain_friction",
        "MuJoCo's own friction defaults: no torsional friction (condim 3), no noslip pass, "
        "impratio 1",
        {"condim": 3, "noslip_iterations": 0, "impratio": 1.0},
        "sink_in_hand",
    ),
    (
        "mj_pivot_hand",
        "the rotation legs about the hand origin (the harness's earlier legs)",
        {"shake_pivot": "hand"},
        "sink_in_hand",
    ),
)


def disagreement(row) -> str:
    """The class of a grasp the two simulators label differently (docs/simulation.md)."""
    if row["drake"] == "refused":
        return "Drake refused: its open hand overlaps the object (the palm spheres)"
    if row["drake"] == "error":
        return "Drake error: its closing refused the grasp"
    if row["mujoco"] == "held" and row["dk_protocol_rad"] > PIVOT:
        return (
            f"Drake dropped after the object turned > {PIVOT} rad in the hand (MuJoCo's "
            "torsional friction held it: second_opinion_pivots.py)"
        )
    if row["mujoco"] == "held":
        return "Drake dropped, MuJoCo held, without a pivot"
    if row["mj_closing_mm"] > SQUIRT:
        return "MuJoCo's free object left the fingers during the closing"
    failed = str(row["mujoco_failed_at"] or "")
    if failed.startswith("shake_rotate"):
        return "MuJoCo dropped in a rotation leg of the shake, Drake held"
    if failed.startswith("shake_translate"):
        return "MuJoCo dropped in a translation leg of the shake, Drake held"
    if failed in ("lift", "hold"):
        return f"MuJoCo dropped in the {failed}, Drake held"
    return "MuJoCo not held at the end (a finger below 0.5 N or the lift short), Drake held"


def kappa(a: np.ndarray, b: np.ndarray) -> float:
    """Cohen's kappa of two boolean label vectors."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    observed = float(np.mean(a == b))
    expected = float(np.mean(a) * np.mean(b) + np.mean(~a) * np.mean(~b))
    return float("nan") if expected == 1.0 else (observed - expected) / (1.0 - expected)


def run(args) -> tuple[list[dict], dict]:
    from drake_grasp.field.label import object_frame_offset
    from drake_grasp.hands import load_hand
    from drake_grasp.sim.trial_types import GraspTrial
    from drake_grasp.trials import grasp_object as object_of

    out = Path(args.out or tempfile.mkdtemp(prefix="second_opinion_"))
    objects = make_objects(out / "meshes", args.objects)
    hand = load_hand("panda")
    squeeze = float(args.squeeze if args.squeeze is not None else hand.max_force)
    rng = np.random.default_rng(args.seed)
    per_object = [args.grasps // len(objects)] * len(objects)
    for k in range(args.grasps - sum(per_object)):
        per_object[k] += 1
    rows, timing = [], {"mujoco_cpu": 0.0, "drake_wall": 0.0, "drake_cpu": 0.0}
    for obj, count in zip(objects, per_object):
        grasp_object = object_of(
            GraspTrial(
                object=str(obj["path"]), mass=obj["mass"], friction=obj["friction"], hand="panda"
            )
        )
        mj_object = mjp.MujocoObject.from_grasp_object(grasp_object)
        # The sampler keeps poses whose open hand clears the object by Franka's geometry
        # (the xacro's tip boxes: the point pads lie within them).
        franka = mjp.PandaScene(
            mj_object, mjp.MujocoSettings(coupled_fingers=args.coupled, pads="box")
        )
        X_OM = object_frame_offset(str(obj["path"]))
        grasps = sample_grasps(obj["mesh"], franka, X_OM, count, rng)
        scene = mjp.PandaScene(mj_object, mjp.MujocoSettings(coupled_fingers=args.coupled))
        start = time.process_time()
        poses = [X_OM @ g["X_MA"] for g in grasps]
        mj = [mjp.run_trial(scene, X, squeeze, args.protocol) for X in poses]
        variants = {}
        for column, _, overrides, rule in VARIANTS:
            settings = mjp.MujocoSettings(coupled_fingers=args.coupled, **overrides)
            other = mjp.PandaScene(mj_object, settings)
            variants[column] = [
                mjp.run_trial(other, X, squeeze, args.protocol, drop_rule=rule) for X in poses
            ]
        timing["mujoco_cpu"] += time.process_time() - start
        h5 = write_acronym(
            out / f"{obj['name']}.h5",
            obj["path"],
            [g["X_MA"] for g in grasps],
            obj["mass"],
            obj["friction"],
        )
        drake = _cached_drake(args.drake_from, obj["name"], grasps)
        if drake is None:
            wall, cpu = time.perf_counter(), _children_cpu()
            drake = label_drake(h5, args.protocol, squeeze, args.workers)
            timing["drake_wall"] += time.perf_counter() - wall
            timing["drake_cpu"] += _children_cpu() - cpu
            _save_drake(out, obj["name"], grasps, drake)
        else:
            timing["drake_cached"] = str(args.drake_from)
        # A worker-error row may lack grasp_index (issue 24 item 6): its grasp_id is the index.
        by_index = {int(r.get("grasp_index", r.get("grasp_id", -1))): r for r in drake}
        column = f"held_{args.protocol}"
        for i, (g, m) in enumerate(zip(grasps, mj)):
            d = by_index.get(i, {"status": "missing row", column: None})
            rows.append(
                {
                    "object": obj["name"],
                    "grasp_index": i,
                    "width_mm": 1e3 * g["width"],
                    "depth_mm": 1e3 * g["depth"],
                    "lateral_mm": 1e3 * g["lateral"],
                    "tilt_deg": math.degrees(g["tilt"]),
                    "mujoco": verdict(m.held, m.status),
                    **{c: verdict(v[i].held, v[i].status) for c, v in variants.items()},
                    **{
                        f"{c}_closing_mm": 1e3 * v[i].motion_closing_linear
                        for c, v in variants.items()
                    },
                    "mujoco_failed_at": m.failed_at,
                    "mujoco_status": m.status,
                    "mj_closing_mm": 1e3 * m.motion_closing_linear,
                    "mj_closing_rad": m.motion_closing_angular,
                    "mj_protocol_mm": 1e3 * m.motion_protocol_linear,
                    "mj_protocol_rad": m.motion_protocol_angular,
                    "drake": verdict(d.get(column), str(d.get("status"))),
                    "drake_status": str(d.get("status")),
                    "dk_closing_mm": 1e3 * _motion(d, "motion_closing_linear", "nan"),
                    "dk_closing_rad": _motion(d, "motion_closing_angular", "nan"),
                    "dk_protocol_mm": 1e3
                    * _motion(d, "motion_protocol_linear", "object_displacement"),
                    "dk_protocol_rad": _motion(d, "motion_protocol_angular", "object_rotation"),
                    "dk_penetration_mm": 1e3 * float(d.get("penetration_start") or 0.0),
                }
            )
    timing["squeeze"] = squeeze
    timing["drake_model"] = f"{hand.model_url}, force limit {hand.max_force:g} N"
    timing["out"] = str(out)
    return rows, timing


def _save_drake(out: Path, name: str, grasps: list[dict], rows: list[dict]) -> Path:
    """Drake's rows of one object with the poses they label and the drake_grasp commit, as
    ``drake_<name>.json`` in ``out`` (``--drake-from`` reads them back)."""
    import json

    path = out / f"drake_{name}.json"
    payload = {
        "commit": _commit(),
        "poses": [np.asarray(g["X_MA"]).tolist() for g in grasps],
        "rows": rows,
    }
    path.write_text(json.dumps(payload, default=_plain))
    return path


def _cached_drake(folder, name: str, grasps: list[dict]) -> list[dict] | None:
    """Drake's rows saved by an earlier run in ``folder`` (None without ``--drake-from``);
    SystemExit when its poses are not this run's (another seed, count or sampler)."""
    import json

    if folder is None:
        return None
    path = Path(folder) / f"drake_{name}.json"
    if not path.is_file():
        raise SystemExit(f"--drake-from: no {path}")
    payload = json.loads(path.read_text())
    poses = np.asarray(payload["poses"], dtype=float)
    ours = np.asarray([g["X_MA"] for g in grasps], dtype=float)
    if poses.shape != ours.shape or not np.allclose(poses, ours, atol=1e-12):
        raise SystemExit(f"--drake-from: {path} labels other grasps than this run samples")
    print(f"{name}: Drake's rows from {path} (drake_grasp {payload['commit']})")
    _CACHED_COMMITS.add(str(payload["commit"]))
    return payload["rows"]


#: The drake_grasp commits that labelled the rows ``--drake-from`` read (for the report).
_CACHED_COMMITS: set = set()


def _commit() -> str:
    import subprocess

    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "drake_grasp", "models"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + (" (drake_grasp/ or models/ changed)" if dirty else "")


def _plain(value):
    """JSON for numpy scalars and anything else a row holds."""
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


def _children_cpu() -> float:
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    own = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime + own.ru_utime + own.ru_stime


# ----------------------------------------------------------------------------- the report


def report(rows: list[dict], timing: dict, args) -> str:
    import pandas as pd

    frame = pd.DataFrame(rows)
    frame.to_csv(Path(timing["out"]) / "second_opinion.csv", index=False)
    mj_held = (frame["mujoco"] == "held").to_numpy()
    dk_held = (frame["drake"] == "held").to_numpy()
    n = len(frame)
    agree = float(np.mean(mj_held == dk_held)) if n else float("nan")
    classes = ("held", "dropped", "refused", "error")
    table = pd.crosstab(frame["drake"], frame["mujoco"]).reindex(
        index=classes, columns=classes, fill_value=0
    )
    fingers = "coupled" if args.coupled else "independent"
    lines = [
        args.heading,
        "",
        f"{n} ACRONYM-style Panda grasps on {frame['object'].nunique()} generated objects "
        f"(`{args.protocol}`, squeeze {timing['squeeze']:g} N per finger, seed {args.seed}), each "
        "labelled by drake_grasp's `label_grasps` (Drake, the `panda` hand: "
        f"`{timing['drake_model']}`) and by "
        "`benchmarks/crosscheck/mujoco_panda.py` (MuJoCo "
        f"{_mujoco_version()}, Franka's hand from `franka_description`, "
        f"{fingers} fingers); docs/simulation.md "
        '"Second opinion: MuJoCo" explains the method and the classes of disagreement.',
        "",
        f"**Agreement on held: {agree:.3f}** ({int(np.sum(mj_held == dk_held))}/{n}), Cohen's "
        f"kappa {kappa(mj_held, dk_held):.3f}; held: Drake {int(dk_held.sum())}, MuJoCo "
        f"{int(mj_held.sum())}. A grasp Drake refuses or errs on counts as not held.",
        "",
        "| Drake \\ MuJoCo | " + " | ".join(classes) + " |",
        "|---|" + "---:|" * len(classes),
    ]
    for c in classes:
        lines.append(f"| {c} | " + " | ".join(str(int(table.loc[c, k])) for k in classes) + " |")
    lines += ["", "Per object (agreement on held, held in Drake / MuJoCo, grasps):", ""]
    lines += [
        "| object | agreement | held Drake | held MuJoCo | grasps |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, group in frame.groupby("object", sort=False):
        a, b = group["drake"] == "held", group["mujoco"] == "held"
        lines.append(
            f"| {name} | {np.mean(a == b):.2f} | {int(a.sum())} | {int(b.sum())} | {len(group)} |"
        )
    both = frame[(frame["drake"] == "held") & (frame["mujoco"] == "held")]
    if len(both):
        lines += [
            "",
            "Motion of the grasps both hold (median; object relative to the hand): closing "
            f"Drake {both['dk_closing_mm'].median():.2f} mm / {both['dk_closing_rad'].median():.3f}"
            f" rad, MuJoCo {both['mj_closing_mm'].median():.2f} mm / "
            f"{both['mj_closing_rad'].median():.3f} rad; protocol Drake "
            f"{both['dk_protocol_mm'].median():.2f} mm / {both['dk_protocol_rad'].median():.3f} "
            f"rad, MuJoCo {both['mj_protocol_mm'].median():.2f} mm / "
            f"{both['mj_protocol_rad'].median():.3f} rad.",
        ]
    lines += [
        "",
        f"CPU: MuJoCo {timing['mujoco_cpu'] / max(n, 1):.2f} s per grasp (one process, the "
        f"{1 + len(VARIANTS)} MuJoCo runs together), Drake "
        + (
            f"rows reused from `{timing['drake_cached']}` (`--drake-from`; labelled at "
            f"drake_grasp {', '.join(sorted(_CACHED_COMMITS))})."
            if "drake_cached" in timing
            else f"{timing['drake_cpu'] / max(n, 1):.2f} s per grasp (the label runs, workers "
            f"included; {timing['drake_wall']:.0f} s wall with {args.workers} workers)."
        ),
    ]
    lines += [
        "",
        "The harness's choices, each switched back to the earlier one on the same grasps "
        f"(`VARIANTS`; a free object moving more than {SQUIRT:g} mm during the closing has left "
        "the fingers):",
        "",
        "| MuJoCo | held | agreement with Drake | kappa | left the fingers while closing |",
        "|---|---:|---:|---:|---:|",
        f"| this harness | {int(mj_held.sum())} | {agree:.3f} | {kappa(mj_held, dk_held):.3f} | "
        f"{int((frame['mj_closing_mm'] > SQUIRT).sum())} |",
    ]
    for column, what, _, _ in VARIANTS:
        held = (frame[column] == "held").to_numpy()
        left = int((frame[f"{column}_closing_mm"] > SQUIRT).sum())
        lines.append(
            f"| {what} | {int(held.sum())} | {np.mean(held == dk_held):.3f} | "
            f"{kappa(held, dk_held):.3f} | {left} |"
        )
    off = frame[mj_held != dk_held].copy()
    if len(off):
        off["class"] = [disagreement(r) for _, r in off.iterrows()]
        lines += ["", "Disagreements by class:", "", "| class | grasps |", "|---|---:|"]
        for name, count in off["class"].value_counts().items():
            lines.append(f"| {name} | {count} |")
    if len(off):
        columns = [
            "object",
            "grasp_index",
            "class",
            "drake",
            "mujoco",
            "mujoco_failed_at",
            "mj_previous",
            "width_mm",
            "depth_mm",
            "lateral_mm",
            "tilt_deg",
            "dk_protocol_mm",
            "dk_protocol_rad",
            "mj_protocol_mm",
            "mj_protocol_rad",
            "mj_closing_mm",
            "dk_penetration_mm",
        ]
        lines += [
            "",
            f"The {len(off)} disagreeing grasps (width: the chord; depth: the pad centre past "
            "the chord's midpoint along the approach; lateral: along the pads' width):",
            "",
            "| " + " | ".join(columns) + " |",
            "|" + "---|" * len(columns),
        ]
        for _, r in off.iterrows():
            cells = []
            for c in columns:
                v = r[c]
                digits = 2 if c.endswith("_rad") else 1
                cells.append(f"{v:.{digits}f}" if isinstance(v, float) else str(v))
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _mujoco_version() -> str:
    import mujoco

    return mujoco.__version__


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grasps", type=int, default=200)
    parser.add_argument("--objects", type=int, default=len(OBJECTS))
    parser.add_argument("--protocol", default="shake", choices=("lift", "shake"))
    parser.add_argument("--squeeze", type=float, default=None, help="N per finger")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None)
    parser.add_argument(
        "--coupled", action="store_true", help="MuJoCo's fingers coupled (Franka's <mimic>)"
    )
    parser.add_argument("--heading", default=SECTION, help="the RESULTS.md section to write")
    parser.add_argument(
        "--drake-from",
        default=None,
        help="a folder of an earlier run's drake_<object>.json: reuse its Drake rows (same "
        "seed, grasps and objects; only while Drake's physics is unchanged)",
    )
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    if args.grasps < args.objects:
        raise SystemExit("--grasps must be at least --objects")
    rows, timing = run(args)
    text = report(rows, timing, args)
    print(text)
    if not args.no_write:
        write_section(args.heading, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
