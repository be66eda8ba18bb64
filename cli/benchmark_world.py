"""The synthetic benchmark world: labelled known cameras, an unlabelled new camera and its
validation frames, as shard sets (used by ``make demo`` and ``bench/heterologous.py``).

``ssdg synth`` renders three scenes; the third is the new camera. Every scene is rendered
with ``max(frames, 3 * val_frames)`` frames ``frame_interval`` simulated seconds apart, so
the new scene's ``val`` split (its last third) holds at least ``val_frames`` frames while
the training sets stay small: the known scenes' first ``frames`` frames are the labelled
set and the new scene's first ``2 * frames // 3`` frames its unlabelled set (as a world
of ``frames`` frames per scene would split them). Frames 10 s apart spread 20 frames over
about five 42 s signal cycles, as frames sampled from hours of video are.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sgv3d_cli.steps import Steps
from sgv3d_data.import_dataset import import_dataset
from sgv3d_data.jobs import JobOptions
from sgv3d_data.readers import ImportConfig
from sgv3d_data.synth import SynthConfig, generate
from sgv3d_data.synth.traffic import TrafficConfig


@dataclass(frozen=True)
class WorldConfig:
    """What :func:`benchmark_world` renders and imports.

    Attributes:
        frames: labelled frames per known scene.
        val_frames: at least this many validation frames of the new camera.
        size: rendered image size ``WIDTHxHEIGHT``.
        frame_interval: simulated seconds between consecutive frames.
        seed: world seed.
        unlabeled_share: < 1 keeps that leading share of the new camera's unlabelled frames
            for SSDG; the ``homologous`` set (the same frames with their labels) keeps all.
        homologous: also import the ``homologous`` set (the benchmark's reference).
    """

    frames: int = 30
    val_frames: int = 110
    size: str = "640x360"
    frame_interval: float = 10.0
    seed: int = 0
    unlabeled_share: float = 1.0
    homologous: bool = True

    @property
    def new_camera(self) -> str:
        """Camera id of the new (held-out, last) scene."""
        return f"scene{self.synth().scenes - 1}"

    def synth(self) -> SynthConfig:
        """The :class:`~sgv3d_data.synth.SynthConfig` of the rendered world."""
        width, height = (int(v) for v in self.size.lower().split("x"))
        return SynthConfig(scenes=3, heldout_scenes=1, frames=max(self.frames, 3 * self.val_frames), width=width,
                           height=height, seed=self.seed, traffic=TrafficConfig(frame_interval_s=self.frame_interval))


def _split(world: Path, name: str, ids: list[str]) -> str:
    """Write ``ImageSets/<name>.txt`` holding ``ids`` (frame ids, in order); returns ``name``."""
    (world / "ImageSets" / f"{name}.txt").write_text("\n".join(ids) + "\n")
    return name


def benchmark_world(out: Path, config: WorldConfig, steps: Steps) -> dict[str, Path]:
    """Render the world into ``out/world`` and import ``out/shards/<role>``; returns
    ``{"labeled", "unlabeled", "val"[, "homologous"]: shard set}``. Each step is skipped when
    done (``steps``)."""
    world = out / "world"
    synth = config.synth()

    def render(resuming: bool) -> int:
        generate(world, synth, overwrite=resuming)
        return 0

    steps.run("synth", world, render)
    new_scene = synth.scenes - 1
    labeled = _split(world, f"train_first{config.frames}",
                     [synth.frame_id(i, t) for i in range(new_scene) for t in range(config.frames)])
    unlabeled_ids = [synth.frame_id(new_scene, t) for t in range((2 * config.frames) // 3)]
    all_unlabeled = _split(world, f"unlabeled_first{len(unlabeled_ids)}", unlabeled_ids)
    kept = unlabeled_ids[:max(1, round(config.unlabeled_share * len(unlabeled_ids)))]
    unlabeled = _split(world, f"unlabeled_first{len(kept)}", kept) if len(kept) < len(unlabeled_ids) \
        else all_unlabeled
    roles = {"labeled": (labeled, "labeled"), "unlabeled": (unlabeled, "unlabeled"), "val": ("val", "labeled")}
    if config.homologous:
        roles["homologous"] = (all_unlabeled, "labeled")
    shards = {}
    (out / "shards").mkdir(parents=True, exist_ok=True)
    for role, (split, kind) in roles.items():
        shards[role] = out / "shards" / role
        import_config = ImportConfig(split=split, kind=kind, allow_empty_labels=True)
        steps.run("import", shards[role], lambda _: import_dataset(world, shards[role], import_config,
                                                                   JobOptions(progress=False))[0].exit_code)
    return shards
