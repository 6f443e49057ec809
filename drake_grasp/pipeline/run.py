"""A batch: the grasps of a run, processed in worker processes, written as a results table.

:func:`run_pipeline` builds the jobs (:func:`build_jobs`: a contacts file, a poses file or the
stand-in sampler), processes them (:func:`run_jobs`: worker processes from a ``spawn``
context, each with its own optimisers and diagrams, returning plain numbers) and writes
``results.parquet``, ``results.csv``, ``summary.md``, ``figures/`` and ``replay.html``.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd

from drake_grasp.force.edge_sweep import force_against_edges
from drake_grasp.geometry.rays import ray_exit
from drake_grasp.initial.standin import (
    InitialPose,
    load_contacts,
    load_gripper_poses,
    sample_initial_poses,
)
from drake_grasp.mechanics.grasp import Grasp
from drake_grasp.pipeline.config import RESULT_COLUMNS, GraspJob, PipelineConfig
from drake_grasp.pipeline.report import write_report
from drake_grasp.pipeline.stages import process_grasp


def _worker(args) -> dict:
    job, config, replay_dir = args
    return process_grasp(job, config, replay_dir)


# ----------------------------------------------------------------------------- batch


def build_jobs(config: PipelineConfig) -> list[GraspJob]:
    """The grasps of a run: from ``contacts_file``, ``poses_file``, a ``policy``
    (:func:`drake_grasp.initial.policy.policy_initial_poses`) or the stand-in sampler."""
    if config.contacts_file:
        return [GraspJob(g.grasp_id, contacts=g) for g in load_contacts(config.contacts_file)]
    if config.poses_file:
        return [GraspJob(p.grasp_id, pose=p) for p in load_gripper_poses(config.poses_file)]
    obj = config.grasp_object()
    if config.policy:
        from drake_grasp.initial.policy import policy_initial_poses

        poses = policy_initial_poses(config.policy, config.grasps, config.seed, obj, config.hand)
    else:
        poses = sample_initial_poses(config.grasps, config.seed, half_extent=_half_extent(obj))
    return [
        GraspJob(p.grasp_id, pose=sampled_pose_in_object_frame(p, obj.rest_rotation, obj.grasp_yaw))
        for p in poses
    ]


def _half_extent(grasp_object) -> float:
    """Half the object's extent along its default closing axis from the centre of mass: the
    scale of the stand-in's offsets (the cube's half edge, 0.025 m)."""
    R = grasp_object.rest_rotation
    yaw = grasp_object.grasp_yaw + math.atan2(R[1, 0], R[0, 0])
    axis_O = R.T @ np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    return ray_exit(grasp_object.shape, grasp_object.center_of_mass, axis_O)


def sampled_pose_in_object_frame(pose: InitialPose, R_WO, base_yaw: float) -> InitialPose:
    """Map a stand-in pose, whose offsets are drawn in the grasp's frame (x along the face,
    horizontal and across the closing axis; z the height), into the object frame O at rest:
    p_O = R_OW R_z(yaw_O + base_yaw) [dx, 0, dz]. For the upright cube this is the identity;
    for the prism standing on its end the height error becomes O's y."""
    R = np.asarray(R_WO, dtype=float)
    yaw = float(base_yaw) + math.atan2(R[1, 0], R[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    offset_W = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.asarray(pose.pose[:3])
    offset_O = R.T @ offset_W
    return InitialPose(pose.grasp_id, np.append(offset_O, pose.pose[3]), pose.squeeze_force)


def results_frame(rows: list[dict]) -> pd.DataFrame:
    """Rows -> DataFrame with :data:`RESULT_COLUMNS` first (missing ones as NaN)."""
    frame = pd.DataFrame(rows)
    for column in RESULT_COLUMNS:
        if column not in frame.columns:
            frame[column] = np.nan
    extra = [c for c in frame.columns if c not in RESULT_COLUMNS]
    return frame[list(RESULT_COLUMNS) + extra]


def _default_workers() -> int:
    return max(1, min(4, os.cpu_count() or 1))


def run_jobs(
    jobs: list[GraspJob],
    config: PipelineConfig,
    workers: int | None = None,
    progress: bool = False,
    replay_dir: str | None = None,
) -> list[dict]:
    """Process ``jobs`` (in worker processes from a spawn context when ``workers > 1``) and
    return the rows in job order. ``replay_dir`` records the first job's trials."""
    workers = _default_workers() if workers is None else int(workers)
    tasks = [(job, config, replay_dir if i == 0 else None) for i, job in enumerate(jobs)]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), desc="grasps", unit="grasp")
    rows: list[dict | None] = [None] * len(tasks)
    try:
        if workers <= 1 or len(tasks) <= 1:
            for i, task in enumerate(tasks):
                rows[i] = _worker(task)
                if bar is not None:
                    bar.update(1)
        else:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor, as_completed

            context = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
                futures = {pool.submit(_worker, task): i for i, task in enumerate(tasks)}
                for future in as_completed(futures):
                    i = futures[future]
                    try:
                        rows[i] = future.result()
                    except Exception as exc:  # a dead worker: record it, go on
                        rows[i] = {
                            "grasp_id": tasks[i][0].grasp_id,
                            "status": f"worker failed: {type(exc).__name__}: {exc}"[:300],
                        }
                    if bar is not None:
                        bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return [row for row in rows if row is not None]


def _write_replay_index(out: Path, replay_dir: Path) -> Path | None:
    recordings = [
        p for p in (replay_dir / "initial.html", replay_dir / "combined.html") if p.exists()
    ]
    if not recordings:
        return None
    frames = "\n".join(
        f'<div><h2>{p.stem}</h2><iframe src="{p.relative_to(out).as_posix()}" width="100%" '
        f'height="600"></iframe></div>'
        for p in recordings
    )
    index = out / "replay.html"
    index.write_text(
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>drake-grasp replay</title>"
        "</head><body><h1>One grasp before (initial) and after (combined) optimisation"
        f"</h1>{frames}</body></html>\n"
    )
    return index


def run_pipeline(config: PipelineConfig, progress: bool = False) -> pd.DataFrame:
    """Run a batch and (if ``config.out``) write ``results.parquet``, ``results.csv``,
    ``summary.md``, ``figures/`` and ``replay.html`` there. With ``config.resume`` the grasps
    whose ``grasp_id`` is already in ``out/results.parquet`` are skipped and the table grows.
    """
    jobs = build_jobs(config)
    out = Path(config.out) if config.out else None
    previous = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        table = out / "results.parquet"
        if config.resume and table.exists():
            previous = pd.read_parquet(table)
            done = set(previous["grasp_id"].tolist())
            jobs = [job for job in jobs if job.grasp_id not in done]
    replay_dir = None
    if out is not None and config.simulate and (previous is None or not len(previous)):
        replay_dir = out / "replay"
        replay_dir.mkdir(exist_ok=True)
    rows = run_jobs(
        jobs, config, config.workers, progress, None if replay_dir is None else str(replay_dir)
    )
    frame = results_frame(rows)
    if previous is not None:
        frame = (
            results_frame(previous.to_dict("records") + frame.to_dict("records"))
            if len(frame)
            else previous
        )
    if out is not None:
        frame.to_parquet(out / "results.parquet", index=False)
        frame.to_csv(out / "results.csv", index=False)
        table41 = None
        ok = frame[frame["status"] == "ok"]
        if len(ok):
            table41 = table41_from_row(ok.iloc[0], config)
        write_report(frame, out, table41, title=f"drake-grasp run ({config.object}, {config.hand})")
        if replay_dir is not None:
            _write_replay_index(out, replay_dir)
        (out / "config.txt").write_text(
            "\n".join(f"{k} = {v!r}" for k, v in asdict(config).items()) + "\n"
        )
    return frame


def table41_from_row(row, config: PipelineConfig) -> pd.DataFrame:
    """Table 4.1 for one results row: normal force against s on its initial contacts."""
    n = sum(1 for key in row.index if key.startswith("initial_p") and key.endswith("_x"))
    positions = [[row[f"initial_p{i}_{a}"] for a in "xyz"] for i in range(n)]
    normals = [[row[f"initial_n{i}_{a}"] for a in "xyz"] for i in range(n)]
    obj = config.grasp_object()
    grasp = Grasp.from_arrays(
        positions, normals, obj.friction, obj.torsional_friction, center_of_mass=obj.center_of_mass
    )
    return force_against_edges(
        grasp, obj.weight_wrench(), config.edge_sweep, objective=config.objective
    )
