"""``drake-grasp label``: its flags and its handler (:mod:`drake_grasp.cli` dispatches here;
docs/labelling.md)."""

from __future__ import annotations

import errno
import sys

from drake_grasp.cli_args import (
    EXIT_OUT_OF_SPACE,
    check_writable,
    hand_names,
    nonnegative_int,
    positive_float,
    positive_int,
    resume_command,
)


def add_label_parser(sub) -> None:
    label = sub.add_parser(
        "label",
        help="label the field's grasps (ACRONYM, Contact-GraspNet, graspnetAPI, 4x4 CSV) in "
        "physics",
        description="Simulate every grasp of GRASPS (or a seeded random --grasps N of them) "
        "under --protocol and write results.parquet, results.csv, summary.md (with the "
        "confusion matrix against the file's labels), figures/ and, for ACRONYM input, a "
        "copy of the h5 with grasps/qualities/drake/<protocol> (docs/labelling.md).",
    )
    label.add_argument(
        "grasps_file", metavar="GRASPS", nargs="?", help=".h5, .npz, .npy, .csv or .parquet"
    )
    label.add_argument(
        "--object", default=None, help="the model to simulate (default: the file's object/file)"
    )
    label.add_argument("--mass", type=positive_float, default=None, help="kg override")
    label.add_argument("--friction", type=positive_float, default=None, help="mu override")
    label.add_argument(
        "--scale", type=positive_float, default=None, help="mesh units to metres override"
    )
    label.add_argument("--mesh-root", default=None, help="ACRONYM's dataset root for object/file")
    label.add_argument(
        "--camera-pose",
        default=None,
        help="X_WC as x,y,z,roll,pitch,yaw (m, rad) or a .npy 4x4 (starting with a minus: "
        "--camera-pose=-0.1,...)",
    )
    label.add_argument(
        "--object-pose",
        default=None,
        help="X_WO as x,y,z,roll,pitch,yaw (m, rad) or a .npy 4x4 (starting with a minus: "
        "--object-pose=-0.1,...)",
    )
    label.add_argument("--segment", default=None, help="Contact-GraspNet: one segment id only")
    label.add_argument("--object-id", type=int, default=None, help="graspnetAPI: one object id")
    label.add_argument("--hand", default="panda", help=f"hand (default panda): {hand_names()}")
    label.add_argument(
        "--source-hand",
        default=None,
        help="the two-finger hand the file's grasps were recorded for (default: --hand); "
        "they are relabelled for --hand through the grasp frame (docs/labelling.md)",
    )
    label.add_argument(
        "--protocol",
        default="lift",
        help="a preset (lift, shake, disturb6, acronym, graspgen, dexgraspnet, dexgraspbench) "
        "or a PATH.yaml of one (docs/labelling.md, Presets); default lift",
    )
    label.add_argument(
        "--compare",
        nargs="+",
        metavar="RESULTS",
        default=None,
        help="print one report (markdown) of several runs' results (folders or results "
        "tables): per preset, the confusion, kappa and the largest disagreements, and exit",
    )
    label.add_argument(
        "--print-protocol",
        metavar="PRESET",
        default=None,
        help="print the preset's YAML (every field) and exit: a file to copy and change",
    )
    label.add_argument(
        "--grasps", type=positive_int, default=None, help="a seeded random N (default: all)"
    )
    label.add_argument("--seed", type=nonnegative_int, default=0, help="sample seed (0)")
    label.add_argument(
        "--max-grasps",
        type=positive_int,
        default=None,
        help="most grasps the file may hold (1,000,000; checked before reading)",
    )
    label.add_argument(
        "--squeeze",
        type=positive_float,
        default=None,
        help="N per finger (default: the hand's effort limit)",
    )
    label.add_argument(
        "--refine",
        action="store_true",
        help="also refine each proposal (force optimisation) and label it again",
    )
    label.add_argument(
        "--check", action="store_true", help="read and validate only; print what would run"
    )
    label.add_argument("--out", default="drake_grasp_labels", help="output directory")
    label.add_argument("--workers", type=positive_int, default=None, help="worker processes")
    label.add_argument("--backend", choices=["process", "ray"], default="process")
    label.add_argument("--address", default=None, help="a Ray cluster (needs --backend ray)")
    existing = label.add_mutually_exclusive_group()
    existing.add_argument("--resume", action="store_true", help="continue the results in --out")
    existing.add_argument(
        "--overwrite", action="store_true", help="remove the results in --out first"
    )
    label.add_argument(
        "--force",
        action="store_true",
        help="--resume with another protocol, hand, object, mass, friction, scale, squeeze or "
        "--refine: label every grasp again (never another input or sample; docs/labelling.md)",
    )


def label_command(args) -> int:
    from drake_grasp.errors import GraspInputError
    from drake_grasp.field import grasp_format, read_grasps
    from drake_grasp.field.label import LabelOptions, build_tasks, label_grasps
    from drake_grasp.pipeline.executors import BatchInterrupted
    from drake_grasp.pipeline.journal import OutOfSpaceError

    def fail(message) -> int:
        print(f"drake-grasp label: error: {' '.join(str(message).split())}", file=sys.stderr)
        return 2

    if args.print_protocol is not None:
        from drake_grasp.field.presets import load_preset

        try:
            sys.stdout.write(load_preset(args.print_protocol).to_yaml())
        except GraspInputError as exc:
            return fail(exc)
        return 0
    if args.compare is not None:
        from drake_grasp.field.report import compare_markdown

        try:
            sys.stdout.write(compare_markdown(args.compare))
        except GraspInputError as exc:
            return fail(exc)
        return 0
    if args.grasps_file is None:
        return fail("give GRASPS (a grasp file), --print-protocol PRESET or --compare RESULTS")
    if args.force and not args.resume:
        return fail("--force only applies to --resume")
    options = LabelOptions(
        protocol=args.protocol,
        hand=args.hand,
        object=args.object,
        mass=args.mass,
        friction=args.friction,
        scale=args.scale,
        squeeze=args.squeeze,
        refine=args.refine,
        source_hand=args.source_hand,
        out=args.out,
        workers=args.workers,
        backend=args.backend,
        address=args.address,
        resume=args.resume,
        overwrite=args.overwrite,
        force=args.force,
        progress=True,
    )
    try:
        from drake_grasp.field.label import options_preset

        options_preset(options)  # a bad --protocol is named before the grasps are read
        named = ("acronym", "graspgen")  # formats naming their object: --object replaces it
        acronym = grasp_format(args.grasps_file) in named if args.object else False
        limit = {} if args.max_grasps is None else {"max_grasps": args.max_grasps}
        grasps = read_grasps(
            args.grasps_file,
            **limit,
            mesh_root=args.mesh_root,
            require_mesh=False if acronym else None,
            camera_pose=args.camera_pose,
            object_pose=args.object_pose,
            segment=args.segment,
            object_id=args.object_id,
        ).sample(args.grasps, args.seed)
        if args.check:
            tasks = build_tasks(grasps, options)
            labelled = "with" if grasps.source_labels is not None else "without"
            print(
                f"{len(tasks)} grasps ({grasps.source_format}, {labelled} source labels, "
                f"{grasps.reorthonormalised} rotations re-orthonormalised) of {tasks[0].object} "
                f"(scale {tasks[0].scale:g}); hand {tasks[0].hand}, squeeze "
                f"{tasks[0].squeeze:g} N, protocol {tasks[0].protocol}"
            )
            return 0
        _check_writable_label(args, build_tasks, grasps, options)
        rows = label_grasps(grasps, options)
    except GraspInputError as exc:
        return fail(exc)
    except BatchInterrupted as exc:
        print(f"drake-grasp label: {exc.message}", file=sys.stderr)
        print(f"resume with: {resume_command(args.argv)}", file=sys.stderr)
        return 130
    except (OutOfSpaceError, OSError) as exc:
        if not isinstance(exc, OutOfSpaceError) and exc.errno not in (errno.ENOSPC, errno.EDQUOT):
            raise
        print(
            f"drake-grasp label: error: {' '.join(str(exc).split())}: an infrastructure "
            f"failure, the rows written so far are kept; free space, then resume with: "
            f"{resume_command(args.argv)}",
            file=sys.stderr,
        )
        return EXIT_OUT_OF_SPACE
    from drake_grasp.pipeline.run import setup_failure

    failure = setup_failure([r.get("status") for r in rows])
    if failure is not None:
        print(f"drake-grasp label: error: {failure}; rows in {args.out}/", file=sys.stderr)
        return 1
    statuses = {str(r.get("status")) for r in rows}
    if rows and len(statuses) == 1 and next(iter(statuses)).startswith("refused: "):
        # Every grasp refused for one reason (e.g. a hand without the file's pose convention):
        # nothing was labelled, which is no success.
        print(
            f"drake-grasp label: error: every grasp ({len(rows)}/{len(rows)}) "
            f"{next(iter(statuses))}; rows in {args.out}/",
            file=sys.stderr,
        )
        return 1
    column = options_preset(options).column
    held = sum(1 for r in rows if r.get(column) is True)
    ok = sum(1 for r in rows if r.get("status") == "ok")
    print(f"{held}/{ok} held ({len(rows)} grasps); results in {args.out}/ (summary.md)")
    return 0


def _check_writable_label(args, build_tasks, grasps, options) -> None:
    """Everything is validated before --out is created: the tasks first, then the folder."""
    build_tasks(grasps, options)
    check_writable(args.out)
