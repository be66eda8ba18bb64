"""Ablations of the synthetic heterologous benchmark: one setting changed at a time.

Each ablation variant reruns the self-training loop of ``bench/heterologous.py`` (its
``bsm_ssdg`` method) with one knob changed, for every seed, and is compared with that
benchmark's own run under the same seeds, on the same validation frames:

===============  =========================  ==================================================
ablation         variants (reference)       what it changes
===============  =========================  ==================================================
pose_aug         off (on)                   camera-pose augmentation of teacher and students
bsm_rule         teacher_forced (predicted) the BSM gate / cell labels (project's earlier rule)
height_mode      shift (ray)                how instances move between cameras of other heights
t_conf           0.3, 0.5, 0.9 (0.7)        pseudo-label threshold T_conf
t_iou            0.15 (0.25)                compose 2D-IoU gate (official code 0.15, paper 0.25)
student_init     teacher (imagenet)         where each student's weights start
placement        source (traffic)           where pasted instances go (source: the paper's Eq. 10/11)
shadow           cast (none)                sun shadows cast by pasted instances
===============  =========================  ==================================================

A variant whose teacher equals the reference's (every knob but ``pose_aug`` and
``bsm_rule``) does not train it again: the reference run's teacher steps (and the first
round's predictions and new-camera background, which depend only on the teacher) are
hard-linked into the variant's folder, so the self-training loop skips them. Every
variant runs ``--rounds`` rounds (default 1); its students are compared with the
reference's students of the same round, and a variant with its own teacher compares the
teachers too. Differences are paired (same seeds, same bootstrap frame draws).

Run after ``bench/heterologous.py`` with the same run options (``--out`` included)::

    python bench/heterologous_ablations.py [--ablations pose_aug bsm_rule ...] [--seeds 0 1] [--rounds 1]

Writes ``docs/results/heterologous_ablations.json`` and prints one Markdown table per ablation.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from dataclasses import asdict
from pathlib import Path

from _processes import run_in_processes
from heterologous import (add_run_options, diagnostics_of, diagnostics_table, epochs_of, model_options_of, settings_of,
                          ssdg_options_of, world_of)
from sgv3d_cli.selftrain import self_train, selftrain_config
from sgv3d_data.evaluation import load_frames
from sgv3d_data.evaluation.bootstrap import Resampling
from sgv3d_data.evaluation.comparison import difference_entry, evaluation_stamp, method_entry, run_counts
from sgv3d_data.evaluation.rules import RULES

#: ``{ablation: (reference label, {variant label: selftrain_config overrides})}``.
ABLATIONS = {
    "pose_aug": ("on", {"off": {"pose_aug": False}}),
    "bsm_rule": ("predicted", {"teacher_forced": {"bsm_rule": "teacher_forced"}}),
    "height_mode": ("ray", {"shift": {"height_mode": "shift"}}),
    "t_conf": ("0.7", {"0.3": {"t_conf": 0.3}, "0.5": {"t_conf": 0.5}, "0.9": {"t_conf": 0.9}}),
    "t_iou": ("0.25", {"0.15": {"t_iou": 0.15}}),
    "student_init": ("imagenet", {"teacher": {"student_init": "teacher"}}),
    "placement": ("traffic", {"source": {"placement": "source"}}),
    "shadow": ("none", {"cast": {"shadow": "cast"}}),
}
#: Steps of a self-training folder that depend only on the labelled set and the teacher
#: (``cli/selftrain.py`` layout), shared with a variant whose teacher is the reference's.
TEACHER_STEPS = ("backgrounds/labeled", "labeled-masked", "round-0/teacher", "round-0/val-predictions",
                 "round-0/eval.json", "round-1/predictions", "round-1/background-boxes", "backgrounds/unlabeled")
LABELLED_STEPS = ("backgrounds/labeled", "labeled-masked")


def variant_config(args, seed: int, overrides: dict):
    """The loop config of a variant: the benchmark's own, with ``overrides``."""
    epochs = epochs_of(args)
    return selftrain_config(rounds=args.rounds, seed=seed, epochs=epochs["teacher"], student_epochs=epochs["student"],
                            student_steps=epochs["student_steps"],
                            **model_options_of(args), **{**ssdg_options_of(args), **overrides})


def reference_dir(args, seed: int) -> Path:
    """The benchmark's own self-training folder of ``seed`` (its ``bsm_ssdg`` method)."""
    return args.out / f"seed{seed}" / "bsm_ssdg"


def link_steps(reference: Path, variant: Path, steps: tuple[str, ...]) -> None:
    """Hard-link the finished ``steps`` (outputs and ``.done`` markers) of ``reference`` into
    ``variant``; a step not finished in ``reference``, or already present in ``variant``, is left."""
    for step in steps:
        src, dst = reference / step, variant / step
        marker = src.with_name(src.name + ".done")
        if not marker.exists() or dst.exists():
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, dst, copy_function=os.link)
        else:
            os.link(src, dst)
        os.link(marker, dst.with_name(dst.name + ".done"))


def run_variant(args, shards: dict, ablation: str, variant: str, seed: int) -> dict:
    """Train one (ablation, variant, seed) and return its AP table (``self_train``'s rows)."""
    config = variant_config(args, seed, ABLATIONS[ablation][1][variant])
    reference = variant_config(args, seed, {})
    stored = json.loads((reference_dir(args, seed) / "config.json").read_text())
    if json.dumps(stored["teacher"], default=str) != json.dumps(asdict(reference.teacher), default=str):
        raise SystemExit(f"{reference_dir(args, seed)} was trained with other settings than these options: "
                         "give the run options of bench/heterologous.py")
    out = args.out / f"seed{seed}" / "ablations" / f"{ablation}={variant}"
    shared = LABELLED_STEPS if own_teacher(ablation, variant, args) else TEACHER_STEPS
    missing = [s for s in shared if not (reference_dir(args, seed) / f"{s}.done").exists()]
    if missing:
        raise SystemExit(f"{reference_dir(args, seed)} has not finished {', '.join(missing)}: run "
                         "bench/heterologous.py with the same run options first")
    link_steps(reference_dir(args, seed), out, shared)
    return self_train(shards["labeled"], shards["unlabeled"], shards["val"], out, config, quiet=True)


def own_teacher(ablation: str, variant: str, args) -> bool:
    """Whether the variant trains a teacher of its own (it changes the teacher's config, or the
    boxes that mask the new camera's background)."""
    config, reference = variant_config(args, 0, ABLATIONS[ablation][1][variant]), variant_config(args, 0, {})
    return config.teacher != reference.teacher or config.background_t_conf != reference.background_t_conf


def scored(args, shards: dict, pieces: list) -> dict:
    """The results file: per ablation, the reference and each variant, per round, with intervals."""
    gt = load_frames(shards["val"], predictions=False)
    resampling = Resampling.draw(len(gt), args.bootstrap, 0)
    rules = RULES["toolkit"]

    def counts(folder: Path, k: int) -> list:
        return [run_counts(gt, load_frames(folder(seed) / f"round-{k}" / "val-predictions", predictions=True), rules)
                for seed in args.seeds]

    def reference(seed):
        return reference_dir(args, seed)

    ref_counts = {k: counts(reference, k) for k in range(args.rounds + 1)}
    out = {"seeds": list(args.seeds), "val_frames": len(gt), "rounds": args.rounds,
           "settings": {**settings_of(args), "rounds": args.rounds}, "evaluation": evaluation_stamp(rules, resampling),
           "reference": {f"round_{k}": method_entry(c, resampling) for k, c in ref_counts.items()}, "ablations": {}}
    if "homologous" in shards:  # the synthetic truth of the unlabelled frames
        out["reference"]["diagnostics"] = diagnostics_of(
            args, {seed: reference(seed) for seed in args.seeds}, shards)["mean_over_seeds"]
    for ablation in dict.fromkeys(a for a, _ in pieces):
        ref_label, variants = ABLATIONS[ablation]
        entry = {"reference": ref_label, "variants": {}}
        for variant in variants:
            if (ablation, variant) not in pieces:
                continue
            first = 0 if own_teacher(ablation, variant, args) else 1

            def folder(seed, ablation=ablation, variant=variant):
                return args.out / f"seed{seed}" / "ablations" / f"{ablation}={variant}"

            rounds = {}
            for k in range(first, args.rounds + 1):
                runs = counts(folder, k)
                rounds[f"round_{k}"] = {**method_entry(runs, resampling),
                                        "minus_reference": difference_entry(runs, ref_counts[k], resampling)}
            entry["variants"][variant] = {"overrides": ABLATIONS[ablation][1][variant],
                                          "own_teacher": first == 0, **rounds}
            if "homologous" in shards:  # the synthetic truth of the unlabelled frames
                entry["variants"][variant]["diagnostics"] = diagnostics_of(
                    args, {seed: folder(seed) for seed in args.seeds}, shards)["mean_over_seeds"]
        out["ablations"][ablation] = entry
    return out


def markdown_tables(result: dict) -> str:
    """One Markdown table per ablation: Vehicle AP3D (95 % CI) per round, and the difference."""
    lines = []
    rounds = result["rounds"]
    for ablation, entry in result["ablations"].items():
        lines += [f"**{ablation}** (reference: {entry['reference']}, seeds {result['seeds']})", "",
                  "| variant | round | Vehicle AP3D [95 % CI] | minus reference [95 % CI] |", "| --- | --- | --- | --- |"]
        for k in range(rounds + 1):
            ref = result["reference"][f"round_{k}"]
            has = [v for v, e in entry["variants"].items() if f"round_{k}" in e]
            if not has:
                continue
            lines.append(f"| {entry['reference']} (reference) | {k} | {ref['vehicle_ap3d_moderate']:.1f} "
                         f"[{ref['ci95'][0]:.1f}, {ref['ci95'][1]:.1f}] | |")
            for v in has:
                e = entry["variants"][v][f"round_{k}"]
                d = e["minus_reference"]
                lines.append(f"| {v} | {k} | {e['vehicle_ap3d_moderate']:.1f} [{e['ci95'][0]:.1f}, {e['ci95'][1]:.1f}]"
                             f" | {d['mean']:+.1f} [{d['ci95'][0]:+.1f}, {d['ci95'][1]:+.1f}] |")
        lines.append("")
        for v, e in entry["variants"].items():
            if "diagnostics" in e:
                lines += [f"{ablation}={v}: " + diagnostics_table(e["diagnostics"]), ""]
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_options(parser)
    parser.set_defaults(seeds=[0, 1])
    parser.add_argument("--ablations", nargs="+", choices=sorted(ABLATIONS), default=list(ABLATIONS))
    parser.add_argument("--variants", nargs="+", metavar="ABLATION=VARIANT",
                        help="only these variants of the chosen ablations (e.g. t_conf=0.3) [default: all]")
    parser.add_argument("--rounds", type=int, default=1, help="student rounds of every variant")
    parser.add_argument("--json", type=Path, default=Path("docs/results/heterologous_ablations.json"))
    parser.add_argument("--piece", nargs=3, metavar=("ABLATION", "VARIANT", "SEED"),
                        help=argparse.SUPPRESS)  # child process: run one variant for one seed
    parser.add_argument("--piece-result", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    start = time.monotonic()
    shards = world_of(args)
    if args.piece:
        ablation, variant, seed = args.piece
        table = run_variant(args, shards, ablation, variant, int(seed))
        args.piece_result.write_text(json.dumps(table, indent=2) + "\n")
        return
    pieces = [(a, v) for a in args.ablations for v in ABLATIONS[a][1]
              if not args.variants or f"{a}={v}" in args.variants]
    own_argv = sys.argv[1:] if argv is None else list(argv)

    def command_of(piece):
        ablation, variant, seed = piece
        folder = args.out / f"seed{seed}" / "ablations" / f"{ablation}={variant}"
        path, log = folder / "result.json", folder.with_name(folder.name + ".log")
        folder.mkdir(parents=True, exist_ok=True)
        return ([__file__, *own_argv, "--piece", ablation, variant, str(seed), "--piece-result", str(path)],
                path, log)

    # Variants that train their own teacher first: they take longest.
    order = sorted(pieces, key=lambda p: not own_teacher(*p, args))
    run_in_processes([(a, v, s) for a, v in order for s in args.seeds], command_of, args.parallel)
    for seed in args.seeds:
        if not (reference_dir(args, seed) / f"round-{args.rounds}" / "eval.json").exists():
            raise SystemExit(f"{reference_dir(args, seed)} has no round {args.rounds} yet: rerun this command "
                             "when bench/heterologous.py has finished (finished variants are kept)")
    result = scored(args, shards, pieces)
    result.update(commands=["python bench/heterologous_ablations.py " + " ".join(own_argv)],
                  seconds_this_invocation=round(time.monotonic() - start, 1))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n")
    print(markdown_tables(result))
    print(f"wrote {args.json} in {result['seconds_this_invocation']:.0f} s")


if __name__ == "__main__":
    main()
