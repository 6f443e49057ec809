"""Sources of initial grasps: the stand-in sampler and loaders for a user's own grasps.

The thesis (chapter 5) took its initial grasps from a reinforcement-learning policy in MuJoCo:
the policy closed a parallel-jaw gripper on the cube and the contacts (positions, normals,
forces) were read from the simulator. We do not have that policy. :func:`sample_initial_poses`
is a **stand-in**: it draws gripper approach poses with the spread such a policy shows (contact
offsets up to about 40 % of the half edge along the face, a rotation about the vertical, a
height error) and the excessive squeeze of Table 5.1 (75-160 N per finger). The pipeline then
closes the gripper at that pose in the Drake simulation and reads the contacts from the contact
results, exactly as the thesis read them from MuJoCo. Unlike a learned policy, the stand-in has
no notion of grasp quality: its errors are uniform and independent, not biased towards the
grasps a policy happens to prefer.

Two loaders bring a user's own grasps:

* :func:`load_contacts` reads a CSV or Parquet table of contacts, one row per finger contact::

      grasp_id, finger, px, py, pz, nx, ny, nz, normal_force      (preferred)
      grasp_id, finger, px, py, pz, nx, ny, nz, fx, fy, fz        (alternative)

  ``p`` is p_OC [m] in the object frame O (origin at the centre of mass), ``n`` the OUTWARD
  object normal (normalised here), ``normal_force`` the compressive normal force f_n >= 0 [N].
  With ``fx, fy, fz`` (the force the finger applies to the object, in O, [N]) the normal force
  is ``f_n = -f . n`` and must be >= 0. The force columns are optional (``normal_force`` is
  then NaN for that grasp: position and force optimisation need only geometry).
* :func:`load_gripper_poses` reads a table of 4x4 palm poses X_OP (row-major columns
  ``m00 .. m33``) with a ``grasp_id`` and an optional ``squeeze_force`` [N per finger]; the
  simulated closing at that pose gives the contacts. The simulated gripper only translates and
  yaws about the vertical, so a pose whose z axis is not vertical is rejected.

Malformed files raise :class:`~drake_grasp.errors.GraspInputError` naming the file row (1-based
data row, header excluded) and the column.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from drake_grasp._validation import as_finite_array, is_file, short
from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.transforms import closing_axis
from drake_grasp.hands.radial import STANDIN_SQUEEZE_RANGE

POSITION_COLUMNS = ("px", "py", "pz")
NORMAL_COLUMNS = ("nx", "ny", "nz")
FORCE_COLUMNS = ("fx", "fy", "fz")
POSE_COLUMNS = tuple(f"m{i}{j}" for i in range(4) for j in range(4))


@dataclass(frozen=True, eq=False)
class InitialPose:
    """A gripper approach pose, the input of a simulated closing.

    Attributes:
        grasp_id: identifier carried into the results table.
        pose: ``[x, y, z, yaw]``: the offset of the fingertip midpoint from the object centre,
            in the object frame at rest [m], and the palm's rotation about the vertical [rad]
            relative to the centred grasp (closing axis along O's y axis).
        squeeze_force: commanded normal force per finger [N].
        policy_clipped: for a grasp chosen by a policy, how many of its action's entries lay
            outside [-1, 1] and were clipped (the result column ``policy_clipped``); None
            for other sources.
    """

    grasp_id: int | str
    pose: np.ndarray
    squeeze_force: float
    policy_clipped: int | None = None

    def contact_targets(self, half_width: float) -> np.ndarray:
        """The two fingertip targets (2 x 3, in O) of this pose for an object of half width
        ``half_width`` along the closing axis: ``c +- R_z(yaw) [0, half_width, 0]``, finger 0
        on the +y side."""
        c = np.asarray(self.pose[:3], dtype=float)
        yaw = float(self.pose[3])
        axis = closing_axis(yaw)
        return np.array([c + half_width * axis, c - half_width * axis])


@dataclass(frozen=True, eq=False)
class InitialGrasp:
    """Contacts of an initial grasp (in O), as measured after a closing or read from a file.

    Attributes:
        grasp_id: identifier carried into the results table.
        positions: (n, 3) contact points p_OC [m].
        normals: (n, 3) outward unit object normals.
        normal_forces: (n,) compressive normal forces [N] (NaN where unknown).
        pose: the gripper pose that produced it, if known (see :class:`InitialPose`).
        source: where it came from ("file", "simulation", "kinematic").
        points: per finger, the individual measured contact points behind the summary
            contact (objects with ``positions`` (k, 3), ``normals`` (k, 3) and
            ``normal_forces`` (k,) in O, :class:`drake_grasp.sim.contact_sensor.ContactPoints` for a
            simulated closing); None when unknown (files, kinematic closing).
        hold_points: the same, read at the end of the hold of the trial (the points that
            carried the lifted object; the pads may settle onto more points than at the
            closing), None without a hold.
    """

    grasp_id: int | str
    positions: np.ndarray
    normals: np.ndarray
    normal_forces: np.ndarray
    pose: np.ndarray | None = None
    source: str = "file"
    extra: dict = field(default_factory=dict)
    points: tuple | None = None
    hold_points: tuple | None = None

    @property
    def num_contacts(self) -> int:
        return len(self.positions)


# ----------------------------------------------------------------------------- sampler


def sample_initial_poses(
    num_grasps: int,
    seed: int = 0,
    half_extent: float | None = None,
    max_offset_fraction: float = 0.4,
    max_yaw_deg: float = 12.0,
    squeeze_range: tuple[float, float] = STANDIN_SQUEEZE_RANGE,
    first_id: int = 0,
) -> list[InitialPose]:
    """The RL stand-in: ``num_grasps`` seeded approach poses around the object.

    Each pose draws, independently and uniformly: the fingertip midpoint's offset along the
    face (x) and in height (z) within ``+- max_offset_fraction * half_extent`` (the spread of
    the thesis' learned grasps, about 40 % of the half edge), a yaw about the vertical within
    ``+- max_yaw_deg`` (a yawed closing axis puts the two contacts at different x, a moment
    about z the position controller must remove), and a squeeze force per finger within
    ``squeeze_range`` (Table 5.1: 76-159 N before optimisation). The grasp at index k is the
    same for a given ``seed`` whatever ``num_grasps`` is (one generator per grasp, seeded by
    ``(seed, k)``), so growing a batch keeps the grasps already run. ``half_extent`` is the
    object's half width along the closing axis [m] (None: the thesis cube's half edge).
    """
    if half_extent is None:
        half_extent = _cube_half_extents()[1]
    if isinstance(num_grasps, bool) or not isinstance(num_grasps, int | np.integer):
        raise GraspInputError(f"num_grasps must be an integer >= 0, got {num_grasps!r}")
    if num_grasps < 0:
        raise GraspInputError(f"num_grasps must be an integer >= 0, got {num_grasps!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise GraspInputError(f"seed must be an integer >= 0, got {seed!r}")
    low, high = (float(v) for v in as_finite_array(squeeze_range, "squeeze_range", (2,)))
    if not 0.0 <= low <= high:
        raise GraspInputError(f"squeeze_range must be 0 <= low <= high, got {squeeze_range!r}")
    offset = float(max_offset_fraction) * float(half_extent)
    yaw = math.radians(float(max_yaw_deg))
    poses = []
    for k in range(first_id, first_id + int(num_grasps)):
        rng = np.random.default_rng([int(seed), k])
        dx, dz = rng.uniform(-offset, offset, size=2)
        psi = rng.uniform(-yaw, yaw)
        squeeze = rng.uniform(low, high)
        poses.append(InitialPose(k, np.array([dx, 0.0, dz, psi]), float(squeeze)))
    return poses


def _kinematic_grasp(pose: InitialPose, grasp_id, positions, normals) -> InitialGrasp:
    """The InitialGrasp of a kinematic closing: the commanded squeeze as each normal force."""
    return InitialGrasp(
        pose.grasp_id if grasp_id is None else grasp_id,
        np.array(positions),
        np.array(normals),
        np.full(2, float(pose.squeeze_force)),
        pose=np.asarray(pose.pose, dtype=float).copy(),
        source="kinematic",
    )


def _cube_half_extents() -> np.ndarray:
    """The thesis cube's half edges, from its object description."""
    from drake_grasp.objects.load import load_object

    return load_object("cube").shape.half


def kinematic_closing(pose: InitialPose, half_extents=None, grasp_id=None) -> InitialGrasp:
    """The contacts a rigid parallel jaw closing at ``pose`` makes on an axis-aligned box.

    The fingertips move towards each other along the closing axis a = R_z(yaw) e_y through the
    fingertip midpoint c; each meets the box where the line c + t a leaves it (slab method),
    with the normal of the face it meets. This is the geometry-only model of the closing, used
    when no simulation is run (and by tests as an independent check of the simulated contacts);
    its normal force is the commanded squeeze. ``half_extents`` default: the thesis cube's.
    """
    if half_extents is None:
        half_extents = _cube_half_extents()
    h = as_finite_array(half_extents, "half_extents", (3,))
    c = np.asarray(pose.pose[:3], dtype=float)
    yaw = float(pose.pose[3])
    a = closing_axis(yaw)
    if np.any(np.abs(c) >= h):
        raise GraspInputError(f"the fingertip midpoint {c.tolist()} is outside the box {h}")
    positions, normals = [], []
    for direction in (a, -a):
        # Largest t with |c + t d| <= h on every axis; the face reached is the binding axis.
        with np.errstate(divide="ignore"):
            limits = np.where(np.abs(direction) > 1e-12, (h - c * np.sign(direction)), np.inf)
            limits = limits / np.where(np.abs(direction) > 1e-12, np.abs(direction), 1.0)
        axis = int(np.argmin(limits))
        t = float(limits[axis])
        point = c + t * direction
        normal = np.zeros(3)
        normal[axis] = math.copysign(1.0, direction[axis])
        positions.append(point)
        normals.append(normal)
    return _kinematic_grasp(pose, grasp_id, positions, normals)


def closing_contacts(
    shape, pose: InitialPose, grasp_id=None, R_WO=None, base_yaw: float = 0.0
) -> InitialGrasp:
    """The kinematic closing of :func:`kinematic_closing` on any convex ``shape``
    (:class:`drake_grasp.geometry.shapes.Shape`): each fingertip moves along -+a from far outside
    until it meets the surface where the line c + t a leaves the shape
    (:meth:`Shape.ray_exit`); the normal is ``shape.normal`` there, evaluated a hair outside so
    a polyhedron assigns the face the finger arrives on.

    The closing axis is horizontal in the world: a_W = R_z(base_yaw + yaw) e_y, expressed in O
    as a = R_OW a_W (``R_WO``: the object's rest orientation, identity by default; at rest
    the object's heading is 0), the convention of
    :class:`drake_grasp.sim.trial.GraspTrial`'s ``initial_gripper_pose``; ``base_yaw`` is the
    object's default grasp yaw (:attr:`drake_grasp.objects.description.GraspObject.grasp_yaw`)."""
    c = np.asarray(pose.pose[:3], dtype=float)
    R = np.eye(3) if R_WO is None else as_finite_array(R_WO, "R_WO", (3, 3))
    yaw = float(pose.pose[3]) + float(base_yaw)  # at rest the object's heading is 0
    a = R.T @ closing_axis(yaw)
    inside = float(shape.signed_distance(c)) < 0.0
    scale = float(shape.characteristic_length)
    positions, normals = [], []
    for direction in (a, -a):
        if inside:
            point = np.asarray(shape.ray_exit(c, direction), dtype=float)
        else:
            # a midpoint in a cavity (a bowl, a mug): where a finger closing from outside
            # along the line first touches (exit_distance's rule)
            from drake_grasp.geometry.rays import exit_distance

            reach = exit_distance(shape, c, direction)
            point = np.asarray(shape.project(c + reach * direction), dtype=float)
        positions.append(point)
        normals.append(np.asarray(shape.normal(point + 1e-6 * scale * direction), dtype=float))
    return _kinematic_grasp(pose, grasp_id, positions, normals)


def initial_grasp_from_trial(result, grasp_id, pose=None) -> InitialGrasp:
    """The measured contacts of a simulated closing: ``result.contacts`` (one
    ``drake_grasp.sim.contact_sensor.FingerContact`` per finger, read from Drake's contact
    results after the closing) with the normal forces measured at the end of the trial
    (``result.normal_forces``; the contacts' own forces if missing). Raises RuntimeError when
    a finger is not in contact. Each finger's individual contact points (``contact.points``,
    read at the same instant as the summary contacts) go into ``InitialGrasp.points``."""
    contacts = list(result.contacts)
    missing = [i for i, c in enumerate(contacts) if not c.in_contact]
    if not contacts or missing:
        raise RuntimeError(f"finger(s) {missing or 'all'} not in contact after closing")
    forces = getattr(result, "normal_forces", None)
    if forces is None or len(np.atleast_1d(forces)) != len(contacts):
        forces = [c.normal_force for c in contacts]
    forces = np.asarray(forces, dtype=float)
    if not np.all(np.isfinite(forces)):
        forces = np.array([c.normal_force for c in contacts], dtype=float)
    return InitialGrasp(
        grasp_id,
        np.array([c.position for c in contacts], dtype=float),
        np.array([c.normal for c in contacts], dtype=float),
        forces,
        pose=None if pose is None else np.asarray(pose, dtype=float),
        source="simulation",
        points=_points_of(contacts),
        hold_points=_points_of(getattr(result, "hold_contacts", None) or [None]),
    )


def _points_of(contacts) -> tuple | None:
    """Per finger ``contact.points`` when every finger reports them (non-empty)."""
    points = tuple(getattr(c, "points", None) for c in contacts)
    if any(p is None or len(p.normal_forces) == 0 for p in points):
        return None
    return points


def close_in_simulation(
    pose: InitialPose, object: str = "cube", resolved_hand=None, **trial_options
) -> InitialGrasp:
    """Close the simulated gripper at ``pose`` with its squeeze (no lift, no hold) and read
    the contacts from the contact results: the stand-in for the thesis' MuJoCo roll-out of
    the learned policy. ``trial_options`` are extra ``GraspTrial`` fields; ``resolved_hand``
    the hand their ``hand`` names, resolved once by a caller closing many poses (None: looked
    up, :func:`drake_grasp.trials.run_grasp_trial`)."""
    from drake_grasp.sim.trial_types import GraspTrial
    from drake_grasp.trials import run_grasp_trial

    options = {"lift_height": 0.0, "lift_duration": 0.01, "hold_duration": 0.0, **trial_options}
    result = run_grasp_trial(
        GraspTrial(
            object=object,
            initial_gripper_pose=[float(v) for v in pose.pose],
            squeeze_force=float(pose.squeeze_force),
            **options,
        ),
        resolved_hand,
    )
    if result.status != "ok":
        raise RuntimeError(f"closing at grasp {pose.grasp_id!r} failed: {result.status}")
    return initial_grasp_from_trial(result, pose.grasp_id, pose.pose)


def sample_initial_grasps(
    num_grasps: int, seed: int = 0, object: str = "cube", **sampler_options
) -> list[InitialGrasp]:
    """The RL stand-in end to end: :func:`sample_initial_poses`, then
    :func:`close_in_simulation` for each pose (about half a second of simulation per grasp)."""
    from drake_grasp.hands import DEFAULT_HAND, load_hand

    poses = sample_initial_poses(num_grasps, seed, **sampler_options)
    hand = load_hand(DEFAULT_HAND)  # the trials' hand, resolved once for the batch
    return [close_in_simulation(pose, object, hand) for pose in poses]


# ----------------------------------------------------------------------------- loaders


def _read_table(path) -> pd.DataFrame:
    path = Path(path)
    if not is_file(path):
        raise GraspInputError(f"no such file: {short(path)!r}")
    suffix = path.suffix.lower()
    try:
        if suffix == ".csv":
            _check_csv_fields(path)
            return pd.read_csv(path)
        if suffix in (".parquet", ".pq"):
            return pd.read_parquet(path)
    except (ValueError, OSError) as exc:  # pandas parser errors are ValueErrors
        raise GraspInputError(f"cannot read {str(path)!r}: {exc}") from exc
    raise GraspInputError(f"{str(path)!r}: expected a .csv or .parquet file, got {suffix!r}")


def _check_csv_fields(path: Path) -> None:
    """Every CSV row has as many fields as the header: with an extra field in a row, pandas
    would take the first column as the index and misreport the row's values."""
    with path.open(newline="", encoding="utf-8", errors="replace") as handle:
        reader = csv.reader(handle)
        header = next(reader, None)
        if header is None:
            return
        for row, record in enumerate(reader, start=1):
            if record and len(record) != len(header):
                raise GraspInputError(
                    f"{str(path)!r} row {row}: {len(record)} fields, but the header has "
                    f"{len(header)} ({', '.join(header)})"
                )


def _require_columns(frame: pd.DataFrame, columns, path) -> None:
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise GraspInputError(
            f"{str(path)!r} is missing column(s) {missing}; found {list(frame.columns)}"
        )


def _row_values(frame: pd.DataFrame, columns, row: int, path) -> np.ndarray:
    values = []
    for column in columns:
        value = frame[column].iloc[row]
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if not math.isfinite(number):
            raise GraspInputError(
                f"{str(path)!r} row {row + 1}: column {column!r} must be a finite number, "
                f"got {value!r}"
            )
        values.append(number)
    return np.array(values)


def load_contacts(path) -> list[InitialGrasp]:
    """Read a CSV/Parquet table of contacts (schema in the module docstring), grouped by
    ``grasp_id`` in order of first appearance and sorted by ``finger`` within a grasp."""
    frame = _read_table(path)
    _require_columns(frame, ("grasp_id", "finger", *POSITION_COLUMNS, *NORMAL_COLUMNS), path)
    has_normal_force = "normal_force" in frame.columns
    has_vector = all(c in frame.columns for c in FORCE_COLUMNS)
    if not has_vector and any(c in frame.columns for c in FORCE_COLUMNS):
        raise GraspInputError(
            f"{str(path)!r}: force vector columns must be all of {list(FORCE_COLUMNS)}"
        )
    if frame.empty:
        raise GraspInputError(f"{str(path)!r} has no rows")
    grouped: dict = {}
    for row in range(len(frame)):
        grasp_id = frame["grasp_id"].iloc[row]
        if pd.isna(grasp_id):
            raise GraspInputError(f"{str(path)!r} row {row + 1}: grasp_id is missing")
        grasp_id = grasp_id.item() if hasattr(grasp_id, "item") else grasp_id
        finger = frame["finger"].iloc[row]
        if pd.isna(finger):  # NaN != NaN: it passed the duplicate check
            raise GraspInputError(f"{str(path)!r} row {row + 1}: column 'finger' is missing")
        finger = finger.item() if hasattr(finger, "item") else finger
        position = _row_values(frame, POSITION_COLUMNS, row, path)
        normal = _row_values(frame, NORMAL_COLUMNS, row, path)
        length = float(np.linalg.norm(normal))
        if length < 1e-12:
            raise GraspInputError(
                f"{str(path)!r} row {row + 1}: the normal (nx, ny, nz) has zero length"
            )
        normal = normal / length
        if has_normal_force:
            force = _row_values(frame, ("normal_force",), row, path)[0]
        elif has_vector:
            force = -float(_row_values(frame, FORCE_COLUMNS, row, path) @ normal)
        else:
            force = math.nan
        if force < 0.0:
            raise GraspInputError(
                f"{str(path)!r} row {row + 1}: the normal force must be compressive (>= 0), "
                f"got {force!r} N"
            )
        entries = grouped.setdefault(grasp_id, {})
        if finger in entries:
            raise GraspInputError(
                f"{str(path)!r} row {row + 1}: grasp {grasp_id!r} lists finger {finger!r} twice"
            )
        entries[finger] = (position, normal, force)
    grasps = []
    for grasp_id, entries in grouped.items():
        fingers = sorted(entries)
        grasps.append(
            InitialGrasp(
                grasp_id,
                np.array([entries[f][0] for f in fingers]),
                np.array([entries[f][1] for f in fingers]),
                np.array([entries[f][2] for f in fingers]),
                source="file",
            )
        )
    return grasps


def pose_from_matrix(matrix, name: str = "pose", tolerance: float = 1e-6) -> np.ndarray:
    """``[x, y, z, yaw]`` of a 4x4 homogeneous transform whose rotation is about the vertical.

    Checks: finite, last row ``[0, 0, 0, 1]``, R orthonormal with det +1 (within
    ``tolerance``), and R's z axis vertical (the simulated gripper only yaws).
    """
    X = as_finite_array(matrix, name, (4, 4))
    if not np.allclose(X[3], [0.0, 0.0, 0.0, 1.0], atol=tolerance):
        raise GraspInputError(f"{name}: last row must be [0, 0, 0, 1], got {X[3].tolist()}")
    R = X[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=tolerance) or np.linalg.det(R) < 0.0:
        raise GraspInputError(f"{name}: the rotation block is not a proper rotation: {R.tolist()}")
    if not np.allclose(R[:, 2], [0.0, 0.0, 1.0], atol=tolerance):
        raise GraspInputError(
            f"{name}: the gripper only yaws about the vertical; its z axis must be [0, 0, 1], "
            f"got {R[:, 2].tolist()}"
        )
    return np.array([X[0, 3], X[1, 3], X[2, 3], math.atan2(R[1, 0], R[0, 0])])


def load_gripper_poses(
    path, default_squeeze_force: float = 100.0, max_squeeze_force: float | None = None
) -> list[InitialPose]:
    """Read a CSV/Parquet table of 4x4 gripper poses (columns ``grasp_id``, ``m00`` ..
    ``m33`` row-major, optional ``squeeze_force`` [N]); one :class:`InitialPose` per row.
    A squeeze above ``max_squeeze_force`` (the hand's limit) is a file error: it is never
    clipped.

    The pose is the fingertip midpoint and palm yaw in the object frame at rest (the same
    convention as :class:`InitialPose`)."""
    frame = _read_table(path)
    _require_columns(frame, ("grasp_id", *POSE_COLUMNS), path)
    if frame.empty:
        raise GraspInputError(f"{str(path)!r} has no rows")
    poses, seen = [], set()
    for row in range(len(frame)):
        grasp_id = frame["grasp_id"].iloc[row]
        grasp_id = grasp_id.item() if hasattr(grasp_id, "item") else grasp_id
        if grasp_id in seen:
            raise GraspInputError(f"{str(path)!r} row {row + 1}: duplicate grasp_id {grasp_id!r}")
        seen.add(grasp_id)
        matrix = _row_values(frame, POSE_COLUMNS, row, path).reshape(4, 4)
        pose = pose_from_matrix(matrix, name=f"{str(path)!r} row {row + 1}")
        squeeze = default_squeeze_force
        if "squeeze_force" in frame.columns:
            squeeze = _row_values(frame, ("squeeze_force",), row, path)[0]
            if squeeze <= 0.0:
                raise GraspInputError(
                    f"{str(path)!r} row {row + 1}: squeeze_force must be > 0, got {squeeze!r}"
                )
            if max_squeeze_force is not None and squeeze > max_squeeze_force:
                raise GraspInputError(
                    f"{str(path)!r} row {row + 1}: squeeze_force {squeeze:g} N exceeds the "
                    f"hand's finger force limit {max_squeeze_force:g} N"
                )
        poses.append(InitialPose(grasp_id, pose, float(squeeze)))
    return poses
