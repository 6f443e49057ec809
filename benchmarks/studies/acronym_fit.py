"""The `acronym` preset against FleX's labels on ACRONYM's calibration table (issue 25, item 2:
the fit).

Labels seeded samples of the table's 2,000 Panda grasps (``/work/shared/acronym_calibration``,
read in place, never copied; ``--grasps`` per seed of ``--seeds``, their union the sample) with
the ``acronym`` preset at the given parameter values, and reports, against FleX's
``object_in_gripper``: accuracy, Cohen's kappa, the confusion, and the Spearman rank
correlation of our protocol motion (``motion_protocol_linear``) with FleX's
``object_motion_during_shaking_linear`` over the grasps both hold (FleX's motion of a dropped
object is not a grasp's motion), and both medians (both the metres moved by the origin of the
file's object frame, the point FleX's follow: docs/labelling.md "Against FleX").

Transfer, not memory: each parameter combination (``--param key=v1,v2,...``: a grid over the
preset's free fields, e.g. ``friction``, ``shake.translation_stroke``) labels every sampled
grasp once; then

* **grasp folds**: the grasps are split into ``--folds`` seeded folds; for each, the
  combination with the best kappa (then accuracy) on the other folds is scored on the
  held-out one, and the held-out verdicts of all folds are pooled into one score;
* **table parts**: the grasps are split by the height of their grasp centre (the hand's
  ``grasp_centre_H`` in the gripper frame, the point between the pads, mapped by the grasp
  pose into the table's frame) in the table's frame, whose z is up (the top slab's horizontal
  faces are at z = 0.172-0.197 m of the 0.199 m tall scaled mesh): ``top`` when the centre is
  in the upper quarter of the table's height (z >= z_min + 0.75 (z_max - z_min) = 0.148 m),
  ``legs`` otherwise; the combination chosen on one part is scored on the other.

With one combination (no grid) the folds and parts report that combination's spread: the
evaluation of a chosen combination on seeds not used for choosing (``--tag`` names its
section). Each (combination, seed) is a label run kept in ``--cache`` (resumed, so an
interrupted fit loses at most the grasps in flight).

Usage: ``python benchmarks/studies/acronym_fit.py [--grasps 40] [--seeds 0,1] [--folds 4]
[--workers 2] [--param friction=0.5,1.0] [--param shake.translation_stroke=0.05,0.08]
[--cache /tmp/acronym_fit] [--tag NAME] [--exclude-seeds 0,1 [--exclude-grasps 15]]
[--balanced] [--no-write]``. ``--balanced`` draws each seed's sample half from FleX's
successes and half from its failures (the table's failures are 22 %: a natural sample of 44
held 3 of them, and its kappa hung on one grasp); with ``--exclude-seeds`` it is an evaluation
on grasps a fit never saw.
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

SECTION = "## acronym preset against FleX (issue 25)"
CALIBRATION = Path("/work/shared/acronym_calibration")
TABLE = "Table_99cf659ae2fe4b87b72437fd995483b_0.009700376721042367.h5"
FLEX_SHAKING = "grasps/qualities/flex/object_motion_during_shaking_linear"
COLUMN = "held_acronym"
#: The fraction of the table's height above which a grasp centre is on the top.
TOP_FRACTION = 0.75


def _value(text: str):
    """A --param value: a number, null, or a word."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def parse_grid(params: list[str]) -> list[dict]:
    """``key=v1,v2`` strings -> every combination as a dict (one empty dict without any)."""
    keys, values = [], []
    for item in params:
        if "=" not in item:
            raise SystemExit(f"--param wants key=value[,value...], got {item!r}")
        key, text = item.split("=", 1)
        keys.append(key)
        values.append([_value(v) for v in text.split(",")])
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*values)]


def grasp_parts(grasp_set, mesh_bounds_z) -> np.ndarray:
    """True where a grasp's centre is on the table's top (module docstring)."""
    from drake_grasp.hands import load_hand

    centre_H = np.asarray(load_hand("panda").grasp_centre_H(), dtype=float)
    poses = np.asarray(grasp_set.poses)
    centres = poses[:, :3, :3] @ centre_H + poses[:, :3, 3]
    low, high = mesh_bounds_z
    return centres[:, 2] >= low + TOP_FRACTION * (high - low)


def balanced_sample(full, count: int, seed: int, excluded: set):
    """``count // 2`` FleX successes and as many failures, drawn with ``seed`` from the
    grasps whose ids are not in ``excluded``, in file order."""
    ids = np.asarray(full.grasp_ids, dtype=int)
    labels = np.asarray(full.source_labels, dtype=int)
    free = ~np.isin(ids, sorted(excluded))
    rng = np.random.default_rng(seed)
    chosen = [
        rng.choice(np.flatnonzero(free & (labels == label)), size=count // 2, replace=False)
        for label in (1, 0)
    ]
    return full.subset(np.sort(np.concatenate(chosen)))


def grid_preset(params: dict):
    """The preset of one grid point: the faithful ``shake`` under the name ``acronym`` (the
    column ``held_acronym``) with ``params`` set. Not the shipped ``acronym`` file: its fitted
    values and its description would leak into every grid point and every run's identity."""
    import dataclasses

    from drake_grasp.field.presets import load_preset, with_params

    base = dataclasses.replace(
        load_preset("shake"),
        name="acronym",
        description="a grid point of benchmarks/studies/acronym_fit.py",
        source="shake with the fit's parameters set",
    )
    return with_params(base, {k: v for k, v in params.items() if k != HAND})


#: The grid key that picks the hand (a name or a description file, ``--hand``'s values)
#: instead of a preset field: how a fit tries pad layouts (a hand's geometry, not protocol).
HAND = "hand"

#: The preset's fields that name a label run's folder: those a fit may change.
FOLDER_FIELDS = ("friction", "squeeze", "object_during_closing", "time_step", "shake")


def run_folder(cache: Path, params: dict, seed: int, grasps: int, balanced: bool = False) -> Path:
    """The label run's folder of one (combination, seed, sample size), named by the fields
    of the preset it makes (:data:`FOLDER_FIELDS`): two grids that name one preset share its
    rows."""
    import dataclasses

    preset = dataclasses.asdict(grid_preset(params))
    hand = str(params.get(HAND, "panda"))
    fields = {k: preset[k] for k in FOLDER_FIELDS}
    if hand != "panda":  # the folders of the Panda's runs keep their names
        fields[HAND] = hand
    if preset["gravity"] is not None:  # so do those at the default gravity
        fields["gravity"] = preset["gravity"]
    text = json.dumps(fields, sort_keys=True)
    digest = hashlib.sha256(text.encode()).hexdigest()[:10]
    readable = (
        f"mu{preset['friction']}_{preset['object_during_closing']}"
        f"_stroke{preset['shake']['translation_stroke']}"
        + ("" if hand == "panda" else "_" + Path(hand).stem)
        + ("" if preset["gravity"] is None else f"_g{preset['gravity']}")
    )
    return cache / f"{readable}_{digest}" / f"s{seed}_n{grasps}{'_balanced' if balanced else ''}"


def label(grasp_set, params: dict, workers: int, out: Path) -> tuple[list[dict], float]:
    """Rows of the sample under the acronym preset with ``params`` (resumed from ``out``);
    the wall time."""
    from drake_grasp.field.label import LabelOptions, label_grasps

    preset = grid_preset(params)
    hand = str(params.get(HAND, "panda"))
    options = LabelOptions(preset=preset, hand=hand, workers=workers, out=str(out))
    options.resume = out.exists()
    start = time.perf_counter()
    rows = label_grasps(grasp_set, options)
    return rows, time.perf_counter() - start


def _verdict(value):
    """A row's verdict as a bool, or None (no verdict: a refusal, a failed simulation)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    return None


def scores(rows: list[dict], flex_motion: dict, keep=None) -> dict:
    """Accuracy, kappa, the confusion and the motions' Spearman correlation over ``rows``
    (those whose grasp_index is in ``keep``, when given) with a verdict and a source label."""
    from scipy.stats import spearmanr

    from drake_grasp.field.agreement import agreement

    usable = [
        r
        for r in rows
        if _verdict(r.get(COLUMN)) is not None and r.get("source_label") is not None
        if keep is None or r["grasp_index"] in keep
    ]
    out = {"n": len(usable), "accuracy": float("nan"), "kappa": float("nan"), "confusion": None}
    out.update({"spearman": float("nan"), "n_both_held": 0, "held_ours": float("nan")})
    if not usable:
        return out
    flex = [int(r["source_label"]) for r in usable]
    ours = [int(_verdict(r[COLUMN])) for r in usable]
    result = agreement(flex, ours)
    (tn, fp), (fn, tp) = result.matrix.tolist()
    out.update(accuracy=result.accuracy, kappa=result.kappa, confusion=(tp, fn, fp, tn))
    out["held_ours"] = float(np.mean(ours))
    both = [r for r, o in zip(usable, ours, strict=True) if o and r["source_label"] == 1]
    pairs = [(r.get("motion_protocol_linear"), flex_motion[r["grasp_index"]]) for r in both]
    pairs = [(a, b) for a, b in pairs if a is not None and np.isfinite(a) and np.isfinite(b)]
    out["n_both_held"] = len(pairs)
    if len(pairs) >= 3:
        out["spearman"] = float(spearmanr(*zip(*pairs, strict=True)).statistic)
        ours_m, flex_m = (np.median(v) for v in zip(*pairs, strict=True))
        out["median_motion_ours"], out["median_motion_flex"] = float(ours_m), float(flex_m)
    return out


def at_prevalence(confusion, prevalence: float) -> tuple[float, float]:
    """(accuracy, kappa) of ``confusion`` = (tp, fn, fp, tn) had FleX's success rate been
    ``prevalence``: each FleX success weighs prevalence / (its share of the sample), each
    failure (1 - prevalence) / (its share). A balanced sample measures both classes' rates
    well; the labels a user extends have the table's rate (78 % successes), where a verdict
    that drops a quarter of the successes costs more than a balanced kappa says."""
    tp, fn, fp, tn = (float(v) for v in confusion)
    positives, negatives = tp + fn, fp + tn
    if positives == 0 or negatives == 0:
        return float("nan"), float("nan")
    tpr, tnr = tp / positives, tn / negatives
    accuracy = prevalence * tpr + (1.0 - prevalence) * tnr
    ours = prevalence * tpr + (1.0 - prevalence) * (1.0 - tnr)
    chance = prevalence * ours + (1.0 - prevalence) * (1.0 - ours)
    kappa = (accuracy - chance) / (1.0 - chance) if chance < 1.0 else float("nan")
    return accuracy, kappa


def choose(results: list[tuple[dict, list[dict]]], flex_motion, train, prevalence=None) -> int:
    """The index of the combination with the best kappa (then accuracy) on ``train``; with a
    ``prevalence``, of their values at that FleX success rate (:func:`at_prevalence`)."""
    keyed = []
    for index, (_, rows) in enumerate(results):
        s = scores(rows, flex_motion, train)
        accuracy, kappa = s["accuracy"], s["kappa"]
        if prevalence is not None and s["confusion"] is not None:
            accuracy, kappa = at_prevalence(s["confusion"], prevalence)
        keyed.append((np.nan_to_num(kappa, nan=-2.0), np.nan_to_num(accuracy), -index))
    return -max(keyed)[2]


def _fmt(value) -> str:
    return (
        "—"
        if value is None or (isinstance(value, float) and not np.isfinite(value))
        else (f"{value:.3f}" if isinstance(value, float) else str(value))
    )


def _mm(s: dict) -> str:
    ours, flex = s.get("median_motion_ours"), s.get("median_motion_flex")
    if ours is None:
        return "—"
    return f"{ours * 1e3:.2f} / {flex * 1e3:.2f} ({ours / flex:.1f}x)"


def _at(s: dict, prevalence: float) -> str:
    """The table cell of a combination's accuracy / kappa at FleX's success rate
    ``prevalence`` (:func:`at_prevalence`)."""
    if s["confusion"] is None:
        return " — |"
    accuracy, kappa = at_prevalence(s["confusion"], prevalence)
    return f" {_fmt(accuracy)} / {_fmt(kappa)} |"


def _confusion(s: dict) -> str:
    if s["confusion"] is None:
        return "—"
    tp, fn, fp, tn = s["confusion"]
    return f"{tp}/{fn}; {fp}/{tn}"


def code_commit() -> str:
    """The repository's commit (``+`` when the tree has uncommitted changes)."""
    root = Path(__file__).resolve().parents[2]
    git = ["git", "-C", str(root)]
    head = subprocess.run([*git, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    dirty = subprocess.run(
        [*git, "status", "--porcelain", "--", "drake_grasp"], capture_output=True
    )
    return head.stdout.strip() + ("+" if dirty.stdout.strip() else "") or "unknown"


def _name(params: dict) -> str:
    return json.dumps(params) if params else "preset as shipped"


def main() -> int:
    import h5py
    import trimesh

    from drake_grasp.field import read_grasps

    parser = argparse.ArgumentParser()
    parser.add_argument("--grasps", type=int, default=40, help="grasps per seed")
    parser.add_argument("--seeds", default="0", help="comma-separated sample seeds")
    parser.add_argument("--folds", type=int, default=4)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--param", action="append", default=[], help="key=v1,v2,... (a grid)")
    parser.add_argument("--cache", default="/tmp/acronym_fit", help="label runs kept here")
    parser.add_argument("--tag", default="", help="appended to the section's heading")
    parser.add_argument(
        "--exclude-seeds",
        default="",
        help="leave out the grasps of these seeds' samples (of --grasps each): the fit's, "
        "when evaluating on other seeds",
    )
    parser.add_argument(
        "--balanced",
        action="store_true",
        help="each seed's sample is half FleX successes, half FleX failures (drawn with that "
        "seed from the grasps --exclude-seeds leaves): kappa from as many failures as "
        "successes instead of the table's 22 %% failures",
    )
    parser.add_argument(
        "--exclude-grasps",
        type=int,
        default=None,
        help="the sample size of the --exclude-seeds samples (default: --grasps)",
    )
    parser.add_argument(
        "--exclude-balanced",
        action="store_true",
        help="the --exclude-seeds samples are balanced ones (a balanced fit's grasps)",
    )
    parser.add_argument(
        "--prevalence",
        type=float,
        default=None,
        help="choose by kappa at this FleX success rate (the table's: 0.7795) instead of the "
        "sample's own (a balanced sample's 0.5)",
    )
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    path = CALIBRATION / TABLE
    if not path.is_file():
        print(f"skipped: {path} is absent")
        return 0
    grid = parse_grid(args.param)
    seeds = [int(s) for s in args.seeds.split(",")]
    full = read_grasps(path, mesh_root=CALIBRATION)
    excluded = set()
    for seed in (int(s) for s in args.exclude_seeds.split(",") if s):
        size = args.exclude_grasps or args.grasps
        drawn = (
            balanced_sample(full, size, seed, set())
            if args.exclude_balanced
            else full.sample(size, seed)
        )
        excluded.update(int(i) for i in drawn.grasp_ids)
    samples = {}
    for seed in seeds:
        sample = (
            balanced_sample(full, args.grasps, seed, excluded)
            if args.balanced
            else full.sample(args.grasps, seed)
        )
        keep = [k for k, i in enumerate(sample.grasp_ids) if int(i) not in excluded]
        samples[seed] = sample if len(keep) == len(sample) else sample.subset(np.array(keep))
    with h5py.File(path, "r") as h5:
        scale = float(h5["object/scale"][()])
        flex_all = np.asarray(h5[FLEX_SHAKING], dtype=float)
        mesh_file = CALIBRATION / h5["object/file"][()].decode()
    mesh = trimesh.load(str(mesh_file), force="mesh")
    mesh.apply_scale(scale)
    top = {}
    for sample in samples.values():
        on_top = grasp_parts(sample, mesh.bounds[:, 2])
        top.update({int(i): bool(t) for i, t in zip(sample.grasp_ids, on_top, strict=True)})
    indices = sorted(top)
    flex_motion = {i: float(flex_all[i]) for i in indices}
    parts = {"top": {i for i in indices if top[i]}, "legs": {i for i in indices if not top[i]}}
    # Seed-major: an interrupted fit has every combination on the first seeds.
    by_combo = [({}, 0.0) for _ in grid]
    for seed, sample in samples.items():
        for k, params in enumerate(grid):
            folder = run_folder(Path(args.cache), params, seed, args.grasps, args.balanced)
            rows, seconds = label(sample, params, args.workers, folder)
            print(f"seed {seed} {params}: {seconds:.0f} s", flush=True)
            rows_by_index, wall = by_combo[k]
            for r in rows:
                rows_by_index.setdefault(int(r["grasp_index"]), r)
            by_combo[k] = (rows_by_index, wall + seconds)
    results, walls = [], []
    for params, (rows_by_index, wall) in zip(grid, by_combo, strict=True):
        rows = [rows_by_index[i] for i in indices]
        results.append((params, rows))
        walls.append(wall)
        print(params, scores(rows, flex_motion), f"{wall:.0f} s", flush=True)
    folds = np.array_split(np.random.default_rng(seeds[0]).permutation(indices), args.folds)
    fold_scores, pooled = [], []
    for fold in folds:
        test = {int(i) for i in fold}
        chosen = choose(results, flex_motion, set(indices) - test, args.prevalence)
        fold_scores.append((chosen, scores(results[chosen][1], flex_motion, test)))
        pooled += [r for r in results[chosen][1] if r["grasp_index"] in test]
    part_scores, pooled_parts = [], []
    for train, test in (("top", "legs"), ("legs", "top")):
        chosen = choose(results, flex_motion, parts[train], args.prevalence)
        part_scores.append(
            (train, test, chosen, scores(results[chosen][1], flex_motion, parts[test]))
        )
        pooled_parts += [r for r in results[chosen][1] if r["grasp_index"] in parts[test]]
    best = choose(results, flex_motion, set(indices), args.prevalence)

    flex_rate = float(np.mean([r["source_label"] for r in results[0][1]]))
    statuses = {}
    for r in results[0][1]:
        key = str(r.get("status")).split(":")[0]
        statuses[key] = statuses.get(key, 0) + 1
    heading = SECTION + (f" ({args.tag})" if args.tag else "")
    prevalence = args.prevalence
    lines = [
        heading,
        "",
        f"{len(indices)} grasps (seeds {args.seeds}, {args.grasps} each, their union"
        + (", each half FleX successes, half failures" if args.balanced else "")
        + (f", without those of seeds {args.exclude_seeds}" if args.exclude_seeds else "")
        + ") of "
        f"ACRONYM's calibration table (`{TABLE}`, FleX success rate in the sample "
        f"{flex_rate:.2f}; {len(parts['top'])} on the top, {len(parts['legs'])} on the legs: "
        f"centre height >= {TOP_FRACTION:.0%} of the table's), labelled with the `acronym` preset "
        f"(docs/labelling.md, Presets) at each combination; code at commit {code_commit()} "
        "(`+`: with uncommitted changes under drake_grasp/). Confusion: FleX held: we held / "
        "dropped; FleX dropped: we held / dropped. Spearman: our protocol motion against "
        "FleX's `object_motion_during_shaking_linear` over the grasps both hold; their medians "
        "[mm] (both at the file frame's origin). Statuses of the first combination's rows: "
        + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items()))
        + " (a row without `ok` has no verdict and is not scored).",
        "",
        "| parameters | n | held (ours) | accuracy | kappa | confusion | Spearman (n both held) "
        "| median motion ours / FleX [mm] | wall [s] |"
        + (" at prevalence |" if prevalence else ""),
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
        + (" --- |" if prevalence else ""),
    ]
    for (params, rows), wall in zip(results, walls, strict=True):
        s = scores(rows, flex_motion)
        lines.append(
            f"| {_name(params)} | {s['n']} | {_fmt(s['held_ours'])} | {_fmt(s['accuracy'])} | "
            f"{_fmt(s['kappa'])} | {_confusion(s)} | {_fmt(s['spearman'])} ({s['n_both_held']}) "
            f"| {_mm(s)} | {wall:.0f} |" + (_at(s, prevalence) if prevalence else "")
        )
    lines += [
        "",
        (
            f"`at prevalence`: accuracy / kappa had FleX's success rate been {prevalence} "
            "(each class weighted to it: the table's rate); the choices below are made by "
            "these.\n\n"
            if prevalence
            else ""
        )
        + f"Cross-validated over {args.folds} seeded grasp folds (the combination chosen by kappa "
        "on the other folds, scored on the held-out one; `pooled`: every fold's held-out "
        "verdicts together) and over the table's parts (chosen on one, scored on the other):",
        "",
        "| held out | chosen | n | accuracy | kappa | confusion | Spearman (n) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for k, (chosen, s) in enumerate(fold_scores):
        lines.append(
            f"| fold {k + 1} | {_name(results[chosen][0])} | {s['n']} | {_fmt(s['accuracy'])} | "
            f"{_fmt(s['kappa'])} | {_confusion(s)} | {_fmt(s['spearman'])} ({s['n_both_held']}) |"
        )
    s = scores(pooled, flex_motion)
    lines.append(
        f"| folds pooled | (per fold) | {s['n']} | {_fmt(s['accuracy'])} | {_fmt(s['kappa'])} | "
        f"{_confusion(s)} | {_fmt(s['spearman'])} ({s['n_both_held']}) |"
    )
    for train, test, chosen, s in part_scores:
        lines.append(
            f"| {test} (chosen on {train}) | {_name(results[chosen][0])} | {s['n']} | "
            f"{_fmt(s['accuracy'])} | {_fmt(s['kappa'])} | {_confusion(s)} | "
            f"{_fmt(s['spearman'])} ({s['n_both_held']}) |"
        )
    s = scores(pooled_parts, flex_motion)
    lines.append(
        f"| parts pooled | (per part) | {s['n']} | {_fmt(s['accuracy'])} | {_fmt(s['kappa'])} "
        f"| {_confusion(s)} | {_fmt(s['spearman'])} ({s['n_both_held']}) |"
    )
    lines += [
        "",
        "Best on the whole sample (kappa, then accuracy"
        + (f", at prevalence {prevalence}" if prevalence else "")
        + f"): {_name(results[best][0])}"
        + (
            " (an evaluation sample: the grid's best here is not a choice; the grasps of "
            f"seeds {args.exclude_seeds}, the fit's and any earlier evaluation's, are left out)."
            if args.exclude_seeds
            else "."
        ),
        "The wall column is this run's: a combination whose label runs were kept in "
        "`--cache` resumes them (a trial took about 5-8 s of wall here).",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.no_write:
        write_section(heading, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
