# %% [markdown]
# # Train the SGV3D detector on a synthetic roadside camera and look at its predictions
#
# Run as a script or cell by cell (VS Code / Jupyter `# %%` cells). Set
# `SGV3D_EXAMPLE_QUICK=1` for a seconds-long smoke run (2 small frames, 1 epoch);
# the default (16 frames, 60 epochs, tiny preset) takes tens of minutes on a laptop CPU.
# Outputs go to `SGV3D_EXAMPLE_OUT` (default `example_out/`).

# %%
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from sgv3d_det.data.shards import ShardReader
from sgv3d_det.draw import draw, draw_bev
from sgv3d_det.model.detector import Detector
from sgv3d_det.presets import tiny
from sgv3d_det.train.loop import train

QUICK = os.environ.get("SGV3D_EXAMPLE_QUICK") == "1"
OUT = Path(os.environ.get("SGV3D_EXAMPLE_OUT", "example_out"))
BIN = Path(sys.executable).parent
FRAMES, SIZE, EPOCHS = (2, "320x180", 1) if QUICK else (16, "640x360", 60)

# %% [markdown]
# ## 1. Data: one synthetic camera, imported as a shard set, with hull instance masks for the BSM

# %%
def ssdg(*args):
    subprocess.run([str(BIN / "ssdg"), *map(str, args), "--quiet", "--overwrite"], check=True)


ssdg("synth", OUT / "world", "--scenes", 1, "--heldout-scenes", 0, "--frames", FRAMES, "--size", SIZE)
ssdg("import", OUT / "world", OUT / "labeled", "--split", "train")
ssdg("segment", OUT / "labeled", OUT / "masked", "--segmenter", "hull")

# %% [markdown]
# ## 2. Train the tiny preset (EfficientNet-Lite0, BSM on)

# %%
config = tiny()
config = replace(config, train=replace(config.train, epochs=EPOCHS))
if QUICK:
    config = replace(config, image=replace(config.image, height=96, width=160))
result = train([OUT / "masked"], OUT / "run", config, overwrite=True)
print(f"trained {result.step} steps, final loss {result.loss:.3f}, {result.images_per_second:.2f} img/s")

# %% [markdown]
# ## 3. Predict one frame with the notebook API and draw it

# %%
model = Detector.from_checkpoint(OUT / "run" / "checkpoints" / "last.pt")
row = ShardReader(OUT / "masked")[0]
prediction = model.predict(row.image, row.K, row.cam_from_ground, score_threshold=0.3)
print(f"{len(prediction.boxes)} boxes:", list(zip(prediction.categories, np.round(prediction.scores, 2))))
picture = draw(row.image, row.boxes, row.K, row.cam_from_ground, colour=(255, 255, 0), thickness=1)
picture = draw(picture, prediction.boxes, row.K, row.cam_from_ground, labels=prediction.categories,
               scores=prediction.scores)
bev = draw_bev(model.bev, [(row.boxes, (255, 255, 0)), (prediction.boxes, (0, 255, 0))])
cv2.imwrite(str(OUT / "prediction.png"), cv2.cvtColor(picture, cv2.COLOR_RGB2BGR))
cv2.imwrite(str(OUT / "prediction_bev.png"), cv2.cvtColor(bev, cv2.COLOR_RGB2BGR))
print("ground truth yellow, predictions green:", OUT / "prediction.png", OUT / "prediction_bev.png")
