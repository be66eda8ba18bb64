"""The synthetic heterologous benchmark: the counterpart of SGV3D's Tables 3 and 7.

A synthetic world with labelled scenes (known cameras) and one new scene. For each
training seed it trains and scores on the new scene's val frames:

* ``baseline``   — BEVHeight (BSM off), trained on the known cameras only;
* ``bsm``        — + background suppression;
* ``bsm_ssdg``   — + SSDG self-training, after 1 round and after ``--rounds`` rounds;
* ``homologous`` — reference trained on labelled frames of the new scene itself.

Reports Vehicle / Pedestrian / Cyclist AP3D|R40 moderate (loose IoU), means over seeds
and per seed, with 95 % bootstrap intervals (val frames and seeds resampled) for every
method and for the paired differences (BSM - baseline, SSDG - BSM, round k - round k-1),
to ``docs/results/heterologous.json`` (layout: ``sgv3d_data.evaluation.comparison``) and
a table on stdout.

Usage: python bench/heterologous.py [--seeds 0 1] [--rounds 2] [--frames 30] [--epochs 18] [--student-epochs 11]
                                    [--homologous-epochs 54] [--t-conf 0.7] [--t-iou 0.25] [--t-fg 0.55]
                                    [--unlabeled-share 1.0] [--pseudo-frames]
                                    [--parallel 2] [--bootstrap 1000] [--out bench_out/heterologous]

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

from sgv3d_cli.compare import prediction_sheet
from sgv3d_cli.selftrain import checkpoint_of, self_train, selftrain_config
from sgv3d_cli.steps import Steps
from sgv3d_cli.viz import draw_ap_per_round
from sgv3d_data.evaluation import load_frames
from sgv3d_data.evaluation.comparison import heterologous_results
from sgv3d_data.import_dataset import import_dataset
from sgv3d_data.jobs import JobOptions
from sgv3d_data.readers import ImportConfig
from sgv3d_data.synth import SynthConfig, generate
from sgv3d_data.synth.traffic import TrafficConfig

CLASSES = {"vehicle": "Car", "pedestrian": "Pedestrian", "cyclist": "Cyclist"}


def subset_split(world: Path, split: str, ids: list[str]) -> str:
    """Write ``ImageSets/<split>.txt`` holding ``ids`` (frame ids, in order); returns ``split``."""
    (world / "ImageSets" / f"{split}.txt").write_text("\n".join(ids) + "\n")
    return split


def make_world(out: Path, frames: int, val_frames: int, size: str, frame_interval: float, log: Path,
               unlabeled_share: float = 1.0) -> dict[str, Path]:
    """Synthesise the world and import its splits; returns shard sets by role.

    Every scene is rendered with ``max(frames, 3 * val_frames)`` frames ``frame_interval``
    simulated seconds apart, so the new scene's ``val`` split (its last third) holds at least
    ``val_frames`` frames; the known scenes' first ``frames`` frames are the labelled set and
    the new scene's first ``2 * frames // 3`` frames its unlabelled set (as a world of
    ``frames`` frames per scene would split them). ``unlabeled_share`` < 1 keeps that
    leading share of the unlabelled frames for SSDG; the homologous reference trains on
    all of them.
    """
    world = out / "world"
    steps = Steps(log, quiet=True)
    width, height = (int(v) for v in size.lower().split("x"))
    rendered = max(frames, 3 * val_frames)
    synth = SynthConfig(scenes=3, heldout_scenes=1, frames=rendered, width=width, height=height, seed=0,
                        traffic=TrafficConfig(frame_interval_s=frame_interval))

    def render(resuming: bool) -> int:
        generate(world, synth, overwrite=resuming)
        return 0

    steps.run("synth", world, render)
    new_scene = synth.scenes - 1
    labeled = subset_split(world, f"train_first{frames}",
                           [synth.frame_id(i, t) for i in range(new_scene) for t in range(frames)])
    unlabeled_ids = [synth.frame_id(new_scene, t) for t in range((2 * frames) // 3)]
    all_unlabeled = subset_split(world, f"unlabeled_first{len(unlabeled_ids)}", unlabeled_ids)
    kept = unlabeled_ids[:max(1, round(unlabeled_share * len(unlabeled_ids)))]
    unlabeled = subset_split(world, f"unlabeled_first{len(kept)}", kept) if len(kept) < len(unlabeled_ids) \
        else all_unlabeled
    roles = {"labeled": (labeled, "labeled"), "unlabeled": (unlabeled, "unlabeled"),
             "val": ("val", "labeled"), "homologous": (all_unlabeled, "labeled")}
    shards = {}
    (out / "shards").mkdir(parents=True, exist_ok=True)
    for role, (split, kind) in roles.items():
        shards[role] = out / "shards" / role
        config = ImportConfig(split=split, kind=kind, allow_empty_labels=True)
        steps.run("import", shards[role], lambda _: import_dataset(world, shards[role], config,
                                                                   JobOptions(progress=False))[0].exit_code)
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


def val_predictions(seed_dir: Path, rounds: int) -> dict:
    """Where one seed's methods wrote their val-frame predictions (``self_train``'s layout)."""
    return {"baseline": seed_dir / "baseline" / "round-0" / "val-predictions",
            "rounds": [seed_dir / "bsm_ssdg" / f"round-{k}" / "val-predictions" for k in range(rounds + 1)],
            "homologous": seed_dir / "homologous" / "round-0" / "val-predictions"}


def results_with_intervals(args, shards: dict, settings: dict) -> dict:
    """The results file: every method's per-frame predictions, scored with bootstrap intervals."""
    def load(path):
        return load_frames(path, predictions=True)

    dirs = [val_predictions(args.out / f"seed{seed}", args.rounds) for seed in args.seeds]
    return heterologous_results(
        load_frames(shards["val"], predictions=False), seeds=args.seeds, settings=settings,
        baseline=[load(d["baseline"]) for d in dirs], homologous=[load(d["homologous"]) for d in dirs],
        rounds=[[load(d["rounds"][k]) for d in dirs] for k in range(args.rounds + 1)], resamples=args.bootstrap)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--val-frames", type=int, default=110,
                        help="the new camera's validation frames (at least; the world renders 3x as many per scene)")
    parser.add_argument("--frame-interval", type=float, default=10.0,
                        help="simulated seconds between frames: 10 s spreads 20 frames over about 5 signal cycles")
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
    parser.add_argument("--bootstrap", type=int, default=1000, help="bootstrap resamples of the 95 %% intervals")
    parser.add_argument("--out", type=Path, default=Path("bench_out/heterologous"))
    parser.add_argument("--json", type=Path, default=Path("docs/results/heterologous.json"))
    parser.add_argument("--figures", type=Path, default=Path("docs/images"),
                        help="where heterologous_ap_per_round.png and heterologous_predictions.png go")
    parser.add_argument("--seed-result", type=Path, help=argparse.SUPPRESS)  # child process of --parallel
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    shards = make_world(args.out, args.frames, args.val_frames, args.size, args.frame_interval,
                        args.out / "steps.log", args.unlabeled_share)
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
    settings = {"frames_per_scene": args.frames, "val_frames_requested": args.val_frames,
                "frame_interval_s": args.frame_interval, "size": args.size, "rounds": args.rounds, "epochs": epochs,
                "preset": "tiny", "unlabeled_share": args.unlabeled_share, **ssdg_options}
    result = results_with_intervals(args, shards, settings)
    result.update(per_seed_steps=dict(zip(map(str, args.seeds), per_seed)),
                  commands=["python bench/heterologous.py " + " ".join(sys.argv[1:] if argv is None else argv)],
                  seconds=round(time.monotonic() - start, 1))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n")
    write_figures(args, shards, result["rounds"])
    print(f"{'method':<12}{'vehicle [95 % CI]':>26}{'pedestrian':>12}{'cyclist':>10}")
    for m in ("baseline", "bsm", "bsm_ssdg", "homologous"):
        r = result[m]
        ci = f"[{r['ci95'][0]:.1f}, {r['ci95'][1]:.1f}]"
        print(f"{m:<12}{r['vehicle_ap3d_moderate']:10.2f} {ci:>15}{r['pedestrian_ap3d_moderate']:12.2f}"
              f"{r['cyclist_ap3d_moderate']:10.2f}")
    for name, d in result["differences"].items():
        print(f"{name:<24} vehicle {d['mean']:+.2f} [{d['ci95'][0]:+.1f}, {d['ci95'][1]:+.1f}]")
    print(f"wrote {args.json} in {result['seconds']:.0f} s")


if __name__ == "__main__":
    main()
