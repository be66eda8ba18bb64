"""The synthetic heterologous benchmark: the counterpart of SGV3D's Tables 3 and 7.

A synthetic world with labelled scenes (known cameras) and one new scene. For each
training seed it trains and scores on the new scene's val frames:

* ``baseline``   — BEVHeight (BSM off), trained on the known cameras only;
* ``bsm``        — + background suppression;
* ``bsm_ssdg``   — + SSDG self-training, after 1 round and after ``--rounds`` rounds;
* ``homologous`` — reference trained on labelled frames of the new scene itself.

Reports Vehicle / Pedestrian / Cyclist AP3D|R40 moderate (loose IoU), means over seeds
and per seed, to ``docs/results/heterologous.json`` and a table on stdout.

Usage: python bench/heterologous.py [--seeds 0 1] [--rounds 2] [--frames 30] [--epochs 18] [--student-epochs 11]
                                    [--homologous-epochs 54] [--t-conf 0.7] [--t-iou 0.25] [--t-fg 0.55]
                                    [--unlabeled-share 1.0] [--pseudo-frames]
                                    [--parallel 2] [--out bench_out/heterologous]

The defaults are the run recorded in docs/results.md (about 75 minutes on 2 CPU cores).

``--parallel N`` trains N seeds at once, each in its own process with ``cores / N``
threads (on a 2-core CPU two single-threaded trainings get more done than one
two-threaded one). Every step is resumable: rerunning the same command continues.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from sgv3d_cli.compare import prediction_sheet
from sgv3d_cli.selftrain import checkpoint_of, self_train, selftrain_config
from sgv3d_cli.steps import Steps
from sgv3d_cli.viz import draw_ap_per_round
from sgv3d_data.import_dataset import import_dataset
from sgv3d_data.jobs import JobOptions
from sgv3d_data.readers import ImportConfig
from sgv3d_data.synth import SynthConfig, generate

CLASSES = {"vehicle": "Car", "pedestrian": "Pedestrian", "cyclist": "Cyclist"}


def make_world(out: Path, frames: int, size: str, log: Path, unlabeled_share: float = 1.0) -> dict[str, Path]:
    """Synthesise the world and import its splits; returns shard sets by role.

    ``unlabeled_share`` < 1 keeps that leading share of the new scene's unlabelled frames
    for SSDG (split file ``ImageSets/unlabeled_<percent>.txt``); the homologous reference
    always trains on all of them.
    """
    world = out / "world"
    steps = Steps(log, quiet=True)
    width, height = (int(v) for v in size.lower().split("x"))
    synth = SynthConfig(scenes=3, heldout_scenes=1, frames=frames, width=width, height=height, seed=0)

    def render(resuming: bool) -> int:
        generate(world, synth, overwrite=resuming)
        return 0

    steps.run("synth", world, render)
    unlabeled_split = "unlabeled"
    if unlabeled_share < 1.0:
        ids = (world / "ImageSets" / "unlabeled.txt").read_text().split()
        unlabeled_split = f"unlabeled_{round(100 * unlabeled_share)}"
        keep = ids[:max(1, round(unlabeled_share * len(ids)))]
        (world / "ImageSets" / f"{unlabeled_split}.txt").write_text("\n".join(keep) + "\n")
    roles = {"labeled": ("train", "labeled"), unlabeled_split: (unlabeled_split, "unlabeled"),
             "val": ("val", "labeled"), "homologous": ("unlabeled", "labeled")}
    shards = {}
    (out / "shards").mkdir(parents=True, exist_ok=True)
    for role, (split, kind) in roles.items():
        shards[role] = out / "shards" / role
        config = ImportConfig(split=split, kind=kind, allow_empty_labels=True)
        steps.run("import", shards[role], lambda _: import_dataset(world, shards[role], config,
                                                                   JobOptions(progress=False))[0].exit_code)
    shards["unlabeled"] = shards.pop(unlabeled_split)
    return shards


def scores(row: dict) -> dict:
    return {f"{name}_ap3d_moderate": float(row[cls]) for name, cls in CLASSES.items()}


def run_seed(out: Path, shards: dict, seed: int, rounds: int, epochs: dict, ssdg_options: dict) -> dict:
    """Every method for one training seed: ``{method: {class_ap3d_moderate: x}}``.

    ``epochs``: ``{"teacher", "student", "homologous"}`` epochs (None: the preset's);
    ``ssdg_options``: :func:`~sgv3d_cli.selftrain.selftrain_config` knobs of the SSDG rounds (t_conf, ...).
    """
    base = dict(seed=seed, epochs=epochs["teacher"], student_epochs=epochs["student"])
    baseline = self_train(shards["labeled"], shards["unlabeled"], shards["val"], out / f"seed{seed}" / "baseline",
                          selftrain_config(rounds=0, bsm=False, **base), quiet=True)
    ssdg_dir = out / f"seed{seed}" / "bsm_ssdg"
    table = self_train(shards["labeled"], shards["unlabeled"], shards["val"], ssdg_dir,
                       selftrain_config(rounds=rounds, **base, **ssdg_options), quiet=True)
    homologous = self_train(shards["homologous"], shards["unlabeled"], shards["val"],
                            out / f"seed{seed}" / "homologous",
                            selftrain_config(rounds=0, seed=seed, epochs=epochs["homologous"]), quiet=True)
    return {
        "baseline": scores(baseline[0]),
        "bsm": scores(table[0]),
        "bsm_ssdg_1round": scores(table[1]) if rounds >= 1 else None,
        "bsm_ssdg": scores(table[-1]),
        "homologous": scores(homologous[0]),
        "rounds": [scores(row) for row in table],
    }


def run_seeds_in_processes(argv: list, args) -> list[dict]:
    """Run each seed as a child process, ``args.parallel`` at a time; their per-seed results.

    A child gets this command's own ``argv`` followed by ``--seeds S --parallel 1
    --seed-result PATH`` (argparse keeps the last value of a repeated option), so every
    option reaches it without being listed twice.
    """
    threads = str(max(1, (os.cpu_count() or 1) // args.parallel))
    env = dict(os.environ, OMP_NUM_THREADS=threads, MKL_NUM_THREADS=threads)
    results, running, pending = {}, [], list(args.seeds)
    while pending or running:
        while pending and len(running) < args.parallel:
            seed = pending.pop(0)
            (args.out / f"seed{seed}").mkdir(parents=True, exist_ok=True)
            path, log = args.out / f"seed{seed}" / "result.json", args.out / f"seed{seed}" / "bench.log"
            with open(log, "w") as stream:
                cmd = [sys.executable, __file__, *argv, "--seeds", str(seed), "--parallel", "1",
                       "--seed-result", str(path)]
                proc = subprocess.Popen(cmd, env=env, stdout=stream, stderr=subprocess.STDOUT)
            running.append((seed, path, log, proc))
        time.sleep(5)
        for item in [r for r in running if r[3].poll() is not None]:
            running.remove(item)
            seed, path, log, proc = item
            if proc.returncode != 0:
                raise SystemExit(f"seed {seed} failed (exit {proc.returncode}); see {log}")
            results[seed] = json.loads(path.read_text())
    return [results[seed] for seed in args.seeds]


def write_figures(args, shards: dict, rounds: list[dict]) -> None:
    """AP per round (means over seeds) and baseline vs the last student on val frames (first seed)."""
    args.figures.mkdir(parents=True, exist_ok=True)
    table = [{"round": k, "model": "teacher" if k == 0 else "student",
              **{cls: row[f"{name}_ap3d_moderate"] for name, cls in CLASSES.items()}} for k, row in enumerate(rounds)]
    cv2.imwrite(str(args.figures / "heterologous_ap_per_round.png"), draw_ap_per_round(table))
    seed_dir = args.out / f"seed{args.seeds[0]}"
    last = seed_dir / "bsm_ssdg" / f"round-{args.rounds}" / ("student" if args.rounds else "teacher")
    prediction_sheet(shards["val"], {"baseline": checkpoint_of(seed_dir / "baseline" / "round-0" / "teacher"),
                                     "SGV3D": checkpoint_of(last)},
                     args.figures / "heterologous_predictions.png")


def mean_over(per_seed: list[dict], method: str) -> dict:
    keys = per_seed[0][method].keys()
    return {k: float(np.mean([s[method][k] for s in per_seed])) for k in keys}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--size", default="640x360")
    parser.add_argument("--epochs", type=int, default=18, help="teacher and baseline epochs")
    parser.add_argument("--student-epochs", type=int, default=11, help="student epochs")
    parser.add_argument("--homologous-epochs", type=int, default=54,
                        help="epochs of the reference trained on the new scene's 20 frames (as many steps as 18 of 60)")
    parser.add_argument("--t-conf", type=float, default=0.7, help="pseudo-label confidence threshold")
    parser.add_argument("--t-iou", type=float, default=0.25, help="compose 2D-IoU gate")
    parser.add_argument("--t-fg", type=float, default=None, help="BSM foreground threshold (default: the preset's)")
    parser.add_argument("--unlabeled-share", type=float, default=1.0,
                        help="share of the new scene's unlabelled frames that SSDG sees")
    parser.add_argument("--pseudo-frames", action="store_true",
                        help="students also train on the pseudo-labelled frames themselves")
    parser.add_argument("--parallel", type=int, default=2, help="seeds trained at once, one process each")
    parser.add_argument("--out", type=Path, default=Path("bench_out/heterologous"))
    parser.add_argument("--json", type=Path, default=Path("docs/results/heterologous.json"))
    parser.add_argument("--figures", type=Path, default=Path("docs/images"),
                        help="where heterologous_ap_per_round.png and heterologous_predictions.png go")
    parser.add_argument("--seed-result", type=Path, help=argparse.SUPPRESS)  # child process of --parallel
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    shards = make_world(args.out, args.frames, args.size, args.out / "steps.log", args.unlabeled_share)
    epochs = {"teacher": args.epochs, "student": args.student_epochs or args.epochs,
              "homologous": args.homologous_epochs or args.epochs}
    ssdg_options = {"t_conf": args.t_conf, "t_iou": args.t_iou, "t_fg": args.t_fg, "pseudo_frames": args.pseudo_frames}
    if args.seed_result:
        result = run_seed(args.out, shards, args.seeds[0], args.rounds, epochs, ssdg_options)
        args.seed_result.write_text(json.dumps(result, indent=2) + "\n")
        return
    if args.parallel > 1:
        per_seed = run_seeds_in_processes(sys.argv[1:] if argv is None else list(argv), args)
    else:
        per_seed = [run_seed(args.out, shards, seed, args.rounds, epochs, ssdg_options) for seed in args.seeds]
    methods = ("baseline", "bsm", "bsm_ssdg_1round", "bsm_ssdg", "homologous")
    result = {"seeds": args.seeds, **{m: mean_over(per_seed, m) for m in methods if per_seed[0][m] is not None},
              "per_seed": dict(zip(map(str, args.seeds), per_seed)),
              "rounds_ablation": [{k: float(np.mean([s["rounds"][r][k] for s in per_seed])) for k in
                                   per_seed[0]["rounds"][r]} for r in range(args.rounds + 1)],
              "settings": {"frames_per_scene": args.frames, "size": args.size, "rounds": args.rounds,
                           "epochs": epochs, "preset": "tiny", "unlabeled_share": args.unlabeled_share,
                           **ssdg_options},
              "commands": ["python bench/heterologous.py " + " ".join(sys.argv[1:] if argv is None else argv)],
              "seconds": round(time.monotonic() - start, 1)}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n")
    write_figures(args, shards, result["rounds_ablation"])
    print(f"{'method':<18}{'vehicle':>10}{'pedestrian':>12}{'cyclist':>10}")
    for m in methods:
        if m in result:
            r = result[m]
            print(f"{m:<18}{r['vehicle_ap3d_moderate']:10.2f}{r['pedestrian_ap3d_moderate']:12.2f}"
                  f"{r['cyclist_ap3d_moderate']:10.2f}")
    print(f"wrote {args.json} in {result['seconds']:.0f} s")


if __name__ == "__main__":
    main()
