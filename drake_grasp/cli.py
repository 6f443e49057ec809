"""The ``drake-grasp`` command line.

Subcommands::

    drake-grasp demo                  optimal forces on the thesis cube + the Table 4.1 analogue
    drake-grasp run [--grasps N] [--seed S] [--object NAME] [--hand NAME] [--friction MU]
                    [--mass KG] [--out DIR] [--workers K] [--backend process|ray]
                    [--address ADDR] [--resume [--force] | --overwrite] [--meshcat]
                    [--contacts FILE | --poses FILE | --policy learned|standin|PATH.onnx]
    drake-grasp trial [--object ...] [--squeeze N] [--pose x y z yaw] [--out DIR] [--meshcat]
    drake-grasp train [--steps N] [--seed S] [--out policy.onnx] [--workers K]
    drake-grasp label GRASPS [--object MESH|SDF|URL --mass KG --scale S] [--mesh-root DIR]
                    [--camera-pose P] [--object-pose P] [--hand NAME] [--source-hand NAME]
                    [--protocol PRESET|PATH.yaml] [--grasps N --seed S] [--squeeze F]
                    [--max-grasps N] [--refine] [--check] --out DIR [--workers K]
                    [--backend process|ray] [--address ADDR] [--resume [--force] | --overwrite]
    drake-grasp label --print-protocol PRESET|PATH.yaml   the preset's YAML, to copy and change
    drake-grasp label --compare RESULTS [RESULTS ...]    one report of several label runs

Imports of numpy, pandas and pydrake happen inside the subcommands so that ``--help`` is
instant.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from drake_grasp.cli_args import (
    EXIT_OUT_OF_SPACE,
    check_writable,
    hand_names,
    nonnegative_int,
    positive_float,
    positive_int,
    resolve_hand,
    resume_command,
)
from drake_grasp.cli_label import add_label_parser, label_command


def build_parser() -> argparse.ArgumentParser:
    from drake_grasp.hands import DEFAULT_HAND

    parser = argparse.ArgumentParser(
        prog="drake-grasp",
        description="Turn a rough robotic grasp into a good one: residual position control, "
        "friction-cone force optimisation and a Drake simulation that proves it.",
    )
    sub = parser.add_subparsers(dest="command", metavar="{demo,run,trial,train,label}")

    demo = sub.add_parser(
        "demo", help="optimal forces on the thesis cube and the Table 4.1 analogue"
    )
    demo.add_argument("--objective", default="seed", choices=["seed", "l2", "normal_sum"])

    run = sub.add_parser(
        "run",
        help="the pipeline: initial grasps -> position and force optimisation -> simulation",
        description="Run the pipeline on a batch of grasps and write results.parquet, "
        "results.csv, summary.md, figures/ and replay.html into --out.",
    )
    run.add_argument("--grasps", type=positive_int, default=20, help="number of grasps (20)")
    run.add_argument("--seed", type=nonnegative_int, default=0, help="sampler seed (0)")
    run.add_argument(
        "--object",
        default="cube",
        help="a registered name (cube, hexagonal_prism), an SDF or mesh file, or a package:// URL",
    )
    run.add_argument(
        "--scale", type=positive_float, default=1.0, help="mesh units to metres (e.g. 0.001)"
    )
    run.add_argument(
        "--models-path",
        default=None,
        help="a local copy of Drake's drake_models package (sets DRAKE_MODELS_PATH)",
    )
    run.add_argument("--hand", default=DEFAULT_HAND, help=f"hand name ({hand_names()})")
    run.add_argument(
        "--scene",
        choices=("table", "free"),
        default="table",
        help="table: the object rests on the table; free: no table, the object is held in "
        "place until the fingers close (any approach direction)",
    )
    run.add_argument(
        "--friction", type=positive_float, default=None, help="mu (default: the object's)"
    )
    run.add_argument("--mass", type=positive_float, default=None, help="kg (default: the object's)")
    run.add_argument(
        "--torsional-friction",
        type=positive_float,
        default=None,
        help="gamma [m] of the soft-finger model (default: the object's)",
    )
    run.add_argument("--out", default="drake_grasp_results", help="output directory")
    run.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        help="worker processes or Ray actors (default: cores; on a cluster: its CPUs)",
    )
    run.add_argument(
        "--backend",
        choices=["process", "ray"],
        default="process",
        help="process: worker processes on this machine; ray: Ray actors (local, or the "
        "cluster given by --address; pip install 'drake-grasp[ray]')",
    )
    run.add_argument(
        "--address",
        default=None,
        help="join this Ray cluster (e.g. auto, HOST:6379, ray://HOST:10001); needs --backend ray",
    )
    existing = run.add_mutually_exclusive_group()
    existing.add_argument(
        "--resume",
        action="store_true",
        help="continue the results in --out: run the grasps without a row and those whose "
        "worker died or that were interrupted; keep the others",
    )
    existing.add_argument(
        "--overwrite", action="store_true", help="remove the results in --out first"
    )
    run.add_argument(
        "--force",
        action="store_true",
        help="--resume even if the stored run had another seed, source, object or hand",
    )
    run.add_argument(
        "--meshcat",
        action="store_true",
        help="also show every trial live in Meshcat (replay.html is always written)",
    )
    source = run.add_mutually_exclusive_group()
    source.add_argument("--contacts", help="CSV/Parquet of initial contacts (docs/pipeline.md)")
    source.add_argument("--poses", help="CSV/Parquet of 4x4 gripper poses (docs/pipeline.md)")
    source.add_argument(
        "--policy",
        help="initial grasps from 'learned' (the shipped policy, trained for the parallel jaw: "
        "its default), 'standin' (the uniform stand-in sampler: the other hands' default) or "
        "PATH.onnx (docs/learning.md)",
    )
    run.add_argument(
        "--no-centre",
        action="store_true",
        help="keep the thesis' UFE contacts (skip sliding the grasp axis through the COM)",
    )
    run.add_argument(
        "--no-simulation",
        action="store_true",
        help="optimise only (kinematic closing, no simulated trials)",
    )

    trial = sub.add_parser(
        "trial",
        help="one simulated grasp trial (close, lift, hold)",
        description="Run one GraspTrial (optionally read from YAML with --config; the flags "
        "given override it) and write replay.html, summary.json, summary.txt, logs.csv.",
    )
    trial.add_argument("--config", help="YAML file of GraspTrial fields (yaml_load_typed)")
    trial.add_argument("--object", default=None, help="object name (cube, hexagonal_prism)")
    trial.add_argument("--hand", default=None, help=f"hand name ({hand_names()})")
    trial.add_argument("--friction", type=positive_float, default=None, help="mu override")
    trial.add_argument("--mass", type=positive_float, default=None, help="kg override")
    trial.add_argument("--squeeze", type=positive_float, default=None, help="N per finger")
    trial.add_argument(
        "--pose",
        type=float,
        nargs=4,
        metavar=("X", "Y", "Z", "YAW"),
        default=None,
        help="gripper pose offset in the object frame [m, m, m, rad]",
    )
    trial.add_argument(
        "--max-steps",
        type=positive_int,
        default=None,
        help="most simulated steps the trial may take (GraspTrial.max_steps, 10,000,000)",
    )
    trial.add_argument("--force-controller", action="store_true")
    trial.add_argument("--residual-controller", action="store_true")
    trial.add_argument("--out", default="drake_grasp_trial", help="output directory")
    trial.add_argument("--meshcat", action="store_true")

    train = sub.add_parser(
        "train",
        help="train an initial-grasp policy in GraspEnv (CEM) and export it as ONNX",
        description="Train a tiny policy with the cross-entropy method in the GraspEnv "
        "simulation and write --out (ONNX), its .json sidecar and a learning-curve PNG "
        "(docs/learning.md).",
    )
    train.add_argument("--steps", type=positive_int, default=1920, help="training episodes (1920)")
    train.add_argument("--seed", type=nonnegative_int, default=0, help="seed (0)")
    train.add_argument("--out", default="policy.onnx", help="output ONNX file (policy.onnx)")
    train.add_argument("--workers", type=positive_int, default=2, help="processes (2)")
    train.add_argument("--population", type=positive_int, default=16, help="CEM population")
    train.add_argument(
        "--episodes", type=positive_int, default=4, help="contexts per candidate (4)"
    )
    train.add_argument(
        "--eval-episodes", type=nonnegative_int, default=20, help="final evaluation (20)"
    )
    add_label_parser(sub)
    return parser


def _demo(args) -> int:
    from drake_grasp.pipeline.demo import demo_tables

    print(demo_tables(objective=args.objective))
    return 0


def _run(args) -> int:
    from drake_grasp.errors import GraspInputError
    from drake_grasp.pipeline.config import PipelineConfig
    from drake_grasp.pipeline.executors import BatchInterrupted
    from drake_grasp.pipeline.journal import OutOfSpaceError
    from drake_grasp.pipeline.run import run_pipeline, setup_failure

    if args.force and not args.resume:
        print("drake-grasp run: error: --force only applies to --resume", file=sys.stderr)
        return 2
    try:
        config = _run_config(args, PipelineConfig)
        check_writable(args.out)
        results = run_pipeline(
            config,
            progress=True,
            backend=args.backend,
            address=args.address,
            overwrite=args.overwrite,
            force=args.force,
        )
    except GraspInputError as exc:
        print(f"drake-grasp run: error: {exc}", file=sys.stderr)
        return 2
    except BatchInterrupted as exc:
        print(f"drake-grasp run: {exc.message}", file=sys.stderr)
        print(f"resume with: {resume_command(args.argv)}", file=sys.stderr)
        return 130
    except OutOfSpaceError as exc:
        print(
            f"drake-grasp run: {exc}: an infrastructure failure, the rows written so far are "
            f"kept; free space, then resume with: {resume_command(args.argv)}",
            file=sys.stderr,
        )
        return EXIT_OUT_OF_SPACE
    skipped = results.attrs.get("skipped_journal_lines", 0)
    if skipped:
        print(
            f"drake-grasp run: skipped {skipped} unreadable line(s) of {args.out}/journal.jsonl "
            "(cut, not UTF-8, not JSON or not a results row)",
            file=sys.stderr,
        )
    ok = int((results["status"] == "ok").sum()) if len(results) else 0
    failure = setup_failure(list(results["status"]) if len(results) else [])
    if failure is not None:
        print(f"drake-grasp run: error: {failure}; rows in {args.out}/", file=sys.stderr)
        return 1
    print(f"{ok}/{len(results)} grasps ok; results in {args.out}/ (summary.md, figures/)")
    return 0


def _run_config(args, PipelineConfig):
    """The flags of ``drake-grasp run`` in the config's sections."""
    from drake_grasp.pipeline.config import (
        PositionSection,
        RunSection,
        SourceSection,
        TrialOptions,
        TrialSection,
    )

    if args.models_path:
        import os

        os.environ["DRAKE_MODELS_PATH"] = str(args.models_path)
    run = RunSection(
        object=args.object,
        hand=args.hand,
        scale=args.scale,
        mass=args.mass,
        friction=args.friction,
        torsional_friction=args.torsional_friction,
        grasps=args.grasps,
        seed=args.seed,
        out=args.out,
        workers=args.workers,
        resume=args.resume,
        meshcat=args.meshcat,
        simulate=not args.no_simulation,
        scene=args.scene,
    )
    return PipelineConfig(
        run=run,
        source=SourceSection(
            contacts_file=args.contacts, poses_file=args.poses, policy=args.policy
        ),
        position=PositionSection(centre_on_com=not args.no_centre),
        trial=TrialSection(options=TrialOptions(meshcat=True if args.meshcat else None)),
    )


def _trial(args) -> int:
    from drake_grasp.errors import GraspInputError
    from drake_grasp.sim import trial as simulation
    from drake_grasp.trials import run_trial_and_report

    if args.config:
        from drake_grasp.typed_config import load_yaml

        try:
            trial = load_yaml(args.config, simulation.GraspTrial)
        except GraspInputError as exc:
            print(f"drake-grasp trial: error: {exc}", file=sys.stderr)
            return 2
    else:
        trial = simulation.GraspTrial(squeeze_force=100.0)
    overrides = {
        "object": args.object,
        "hand": args.hand,
        "friction": args.friction,
        "mass": args.mass,
        "squeeze_force": args.squeeze,
        "initial_gripper_pose": None if args.pose is None else list(args.pose),
        "max_steps": args.max_steps,
    }
    for name, value in overrides.items():
        if value is not None:
            setattr(trial, name, value)
    trial.use_force_controller |= args.force_controller
    trial.use_residual_controller |= args.residual_controller
    trial.meshcat |= args.meshcat
    try:
        result = run_trial_and_report(trial, args.out)
    except GraspInputError as exc:
        print(f"drake-grasp trial: error: {exc}", file=sys.stderr)
        return 2
    for key, value in result.summary().items():
        print(f"{key}: {value}")
    print(f"wrote {args.out}/replay.html, summary.json, summary.txt, logs.csv")
    return 0 if result.status == "ok" else 1


def _train(args) -> int:
    from drake_grasp.errors import GraspInputError
    from drake_grasp.learning.cem import CEMConfig, save_training, train_cem

    # Every option with its effective value: the recorded command reproduces the run.
    command = (
        f"drake-grasp train --steps {args.steps} --seed {args.seed} --out {args.out} "
        f"--workers {args.workers} --population {args.population} --episodes {args.episodes} "
        f"--eval-episodes {args.eval_episodes}"
    )
    try:
        if not args.out.lower().endswith(".onnx"):
            raise GraspInputError(f"--out must end in .onnx, got {args.out!r}")
        config = CEMConfig(
            steps=args.steps,
            seed=args.seed,
            population=args.population,
            episodes=args.episodes,
            workers=args.workers,
            eval_episodes=args.eval_episodes,
        )
        result = train_cem(config, progress=True)
        sidecar = save_training(result, args.out, command=command)
    except GraspInputError as exc:
        print(f"drake-grasp train: error: {exc}", file=sys.stderr)
        return 2
    evaluation = sidecar["evaluation"]
    print(
        f"trained {result.episodes} episodes in {result.cpu_time_s:.0f} s CPU "
        f"({result.wall_time_s:.0f} s wall); evaluation: {evaluation}; wrote {args.out}"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.argv = argv
    if args.command is None:
        parser.print_help()
        return 1
    problem = resolve_hand(args)
    if problem is not None:
        print(f"drake-grasp {args.command}: error: {problem}", file=sys.stderr)
        return 2
    handler = {"demo": _demo, "run": _run, "trial": _trial, "train": _train, "label": label_command}
    handler = handler[args.command]
    return handler(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
