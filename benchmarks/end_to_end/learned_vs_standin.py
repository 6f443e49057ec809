"""The learned policy's initial grasps against the stand-in's, same seed (issue 13).

Part 1, initial grasps: for grasp k = 0..n-1 of the same seed, the stand-in's pose
(:func:`drake_grasp.initial.standin.sample_initial_poses`), the learned policy's
(:func:`drake_grasp.initial.policy.policy_initial_poses`, perception error as in training) and,
as a control, the untrained all-zero policy's (the centred grasp at half the force limit, with
the same perception error) are each closed, lifted 10 cm and held 2 s in the DEFAULT trial (the
pipeline's initial trial, not the environment's short one). Reported: held rate, the mean moment
residual eps_tau (3.3) of the measured contacts after the closing, the squeeze.

Part 2, after optimisation: the pipeline (``PipelineConfig``'s ``source.policy`` against the
stand-in) on ``--kinematic`` grasps without simulation and ``--simulated`` grasps with it: both must
reach the optimum (eps_tau ~ 0, the combined normal force m g / (2 mu) = 29.73 N, held).

Replaces the ``## learning`` section of RESULTS.md and writes
docs/images/learning_initial_grasps.png.
"""

from __future__ import annotations

import argparse
import multiprocessing
import resource
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
SECTION = "## learning"


def _trial(args) -> dict:
    """Default trial (close, lift 10 cm in 2 s, hold 2 s) at one initial pose."""
    source, grasp_id, pose_O, squeeze = args
    from drake_grasp import GraspTrial, run_grasp_trial
    from drake_grasp.position.centring import unit_residuals

    result = run_grasp_trial(
        GraspTrial(object="cube", initial_gripper_pose=list(pose_O), squeeze_force=squeeze)
    )
    contacts = list(result.contacts)
    eps_tau = float("nan")
    if contacts and all(c.in_contact for c in contacts):
        eps_tau = unit_residuals([c.position for c in contacts], [c.normal for c in contacts])[1]
    return {
        "source": source,
        "grasp_id": grasp_id,
        "held": bool(result.held),
        "moment_residual": eps_tau,
        "squeeze": squeeze,
        "status": result.status,
        "yaw_deg": float(np.degrees(pose_O[3])),
    }


def initial_grasps(n: int, seed: int, policy: str, workers: int) -> list[dict]:
    from drake_grasp.initial.policy import policy_initial_poses
    from drake_grasp.initial.standin import sample_initial_poses
    from drake_grasp.learning.policy import MLPPolicy
    from drake_grasp.learning.spec import pose_in_object_frame
    from drake_grasp.objects.load import load_object

    cube = load_object("cube")
    sources = {
        "stand-in": sample_initial_poses(n, seed),
        "learned": policy_initial_poses(policy, n, seed, cube),
        "untrained (zero weights)": policy_initial_poses(MLPPolicy(), n, seed, cube),
    }
    tasks = [
        (name, p.grasp_id, pose_in_object_frame(p.pose, cube), p.squeeze_force)
        for name, poses in sources.items()
        for p in poses
    ]
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        return list(pool.map(_trial, tasks))


def pipeline_rows(n_kinematic: int, n_simulated: int, seed: int, policy: str, workers: int):
    from drake_grasp.pipeline.config import PipelineConfig
    from drake_grasp.pipeline.run import run_pipeline

    out = {}
    for label, chosen in (("stand-in", "standin"), ("learned", policy)):
        for mode, n, simulate in (
            ("kinematic", n_kinematic, False),
            ("simulated", n_simulated, True),
        ):
            if n == 0:
                continue
            run = {"grasps": n, "seed": seed, "simulate": simulate, "out": None, "workers": workers}
            frame = run_pipeline(
                PipelineConfig.from_mapping({"run": run, "source": {"policy": chosen}})
            )
            out[(label, mode)] = frame
    return out


def _figure(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(r["source"] for r in rows))
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for i, name in enumerate(names):
        mine = [r for r in rows if r["source"] == name]
        eps = np.array([max(r["moment_residual"], 1e-12) for r in mine])
        squeeze = np.array([r["squeeze"] for r in mine])
        held = np.array([r["held"] for r in mine])
        jitter = np.random.default_rng(i).uniform(-0.15, 0.15, len(mine))
        axes[0].scatter(i + jitter, eps, s=14, c=np.where(held, "tab:green", "tab:red"))
        axes[0].plot([i - 0.3, i + 0.3], [np.nanmean(eps)] * 2, "k-", lw=2)
        axes[1].scatter(i + jitter, squeeze, s=14, c=np.where(held, "tab:green", "tab:red"))
    for ax in axes:
        ax.set_xticks(range(len(names)), [n.replace(" (", "\n(") for n in names])
        ax.grid(alpha=0.3)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("eps_tau, measured contacts [m^2]")
    axes[0].set_title("initial grasps (bar: mean); green held, red dropped")
    axes[1].axhline(29.73, color="k", ls="--", lw=1, label="m g / (2 mu) = 29.73 N")
    axes[1].set_ylabel("squeeze per finger [N]")
    axes[1].legend(loc="upper right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grasps", type=int, default=30, help="initial grasps per source")
    parser.add_argument("--kinematic", type=int, default=10, help="pipeline grasps, no sim")
    parser.add_argument("--simulated", type=int, default=3, help="pipeline grasps, simulated")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--policy", default="learned")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--no-write", action="store_true", help="do not write RESULTS.md")
    args, _ = parser.parse_known_args()

    from drake_grasp.learning.policy import shipped_policy_info

    start, cpu0 = time.perf_counter(), time.process_time()
    rows = initial_grasps(args.grasps, args.seed, args.policy, args.workers)
    pipelines = pipeline_rows(args.kinematic, args.simulated, args.seed, args.policy, args.workers)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = time.process_time() - cpu0 + children.ru_utime + children.ru_stime
    wall = time.perf_counter() - start
    info = shipped_policy_info() if args.policy == "learned" else {}

    lines = [
        SECTION,
        "",
        f"{wall:.0f} s wall, {cpu:.0f} s CPU incl. workers. Policy: "
        f"`{args.policy}`"
        + (
            f" (`{info['command']}`, {info['episodes_trained']} training episodes, "
            f"{info['cpu_time_s']:.0f} s CPU, {info['wall_time_s']:.0f} s wall, {info['date']})"
            if info
            else ""
        )
        + ". Initial grasps: grasp k of seed "
        f"{args.seed} from each source, closed on the 2 kg cube and lifted 10 cm / held 2 s in "
        "the default trial; eps_tau of the contacts measured after the closing. The untrained "
        "policy (all weights zero: the centred grasp at 100 N with the same perception error) "
        "is a control for what centring alone gives.",
        "",
        "| initial grasps (same seed) | n | held | mean eps_tau [m^2] | median eps_tau | "
        "mean eps_tau / stand-in's | squeeze mean [N] (min-max) | commanded yaw mean (min-max) |",
        "|---|---:|---:|---:|---:|---:|---|---|",
    ]
    names = list(dict.fromkeys(r["source"] for r in rows))
    base = np.nanmean([r["moment_residual"] for r in rows if r["source"] == "stand-in"])
    summary = {}
    for name in names:
        mine = [r for r in rows if r["source"] == name]
        eps = np.array([r["moment_residual"] for r in mine])
        sq = np.array([r["squeeze"] for r in mine])
        yaw = np.array([r["yaw_deg"] for r in mine])
        held = sum(r["held"] for r in mine)
        summary[name] = (held / len(mine), np.nanmean(eps))
        lines.append(
            f"| {name} | {len(mine)} | {held}/{len(mine)} | {np.nanmean(eps):.2e} | "
            f"{np.nanmedian(eps):.2e} | {np.nanmean(eps) / base:.2f} | {sq.mean():.1f} "
            f"({sq.min():.1f}-{sq.max():.1f}) | {yaw.mean():.1f} deg ({yaw.min():.1f} to "
            f"{yaw.max():.1f}) |"
        )
    learned_held, learned_eps = summary["learned"]
    standin_held, standin_eps = summary["stand-in"]
    eps_met = "met" if learned_eps <= 0.5 * standin_eps else "NOT met"
    held_met = "met" if learned_held >= standin_held else "NOT met"
    lines += [
        "",
        f"Targets: mean eps_tau at most half the stand-in's: {learned_eps / standin_eps:.2f} "
        f"({eps_met}); held rate at least equal: {learned_held:.2f} vs {standin_held:.2f} "
        f"({held_met}).",
        "",
        "| after the pipeline | grasps | ok | eps_tau optimised (max) | normal_force_combined "
        "[N] (min-max) | held_initial | held_combined | applied_force_combined [N] |",
        "|---|---:|---:|---:|---|---:|---:|---|",
    ]
    for (label, mode), frame in pipelines.items():
        ok = frame[frame["status"] == "ok"]
        combined = ok["normal_force_combined"]
        sim = mode == "simulated"
        lines.append(
            f"| {label}, {mode} | {len(frame)} | {len(ok)} | "
            f"{ok['moment_residual_optimized'].max():.1e} | {combined.mean():.2f} "
            f"({combined.min():.2f}-{combined.max():.2f}) | "
            + (f"{int(ok['held_initial'].sum())}/{len(ok)}" if sim else "-")
            + " | "
            + (f"{int(ok['held_combined'].sum())}/{len(ok)}" if sim else "-")
            + " | "
            + (f"{ok['applied_force_combined'].mean():.2f}" if sim else "-")
            + " |"
        )
    lines += ["", "![initial grasps](../docs/images/learning_initial_grasps.png)"]
    text = "\n".join(lines) + "\n"
    print(text)
    _figure(rows, HERE.parent / "docs" / "images" / "learning_initial_grasps.png")
    if not args.no_write:
        write_section(SECTION, text)


if __name__ == "__main__":
    main()
