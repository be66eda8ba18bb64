"""Rope3D's ROI-mask filter (``--roi-masks``): the centre rule, mask lookup by focal length, both sides filtered."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from sgv3d_data.evaluation import EvalInputError, RoiMasks, evaluate
from sgv3d_data.evaluation.roi import MIN_CENTRE_V, centres_on_mask
from tests.evaluation.builders import frame, obj

FX = 1000.0
K = np.array([[FX, 0, 960], [0, FX, 540], [0, 0, 1]])


def _write_mask(path, white_left_of: int, size=(1080, 1920), grey_at=None):
    image = np.zeros((*size, 3), dtype=np.uint8)
    image[:, :white_left_of] = 255
    if grey_at is not None:
        image[grey_at[1], grey_at[0]] = 254  # not exactly white
    assert cv2.imwrite(str(path), image)
    return path


def test_centre_rule_as_the_official_tool():
    white = np.ones((400, 300), dtype=bool)
    white[250, 100] = False
    boxes = np.array([
        [10, 190, 30, 210.0],     # centre v 200: kept (v >= 200)
        [10, 190, 30, 209.9],     # centre v 199.95 -> int 199: dropped
        [290, 300, 310, 300.0],   # centre u 300 = width: outside
        [-20, 300, 19.9, 300.0],  # centre u -0.05 -> int 0: kept (int truncates toward zero)
        [90, 240, 110, 260.0],    # centre (100, 250) on a black pixel
        [0, 390, 0, 410.0],       # centre v 400 = height: outside
    ])
    assert centres_on_mask(boxes, white).tolist() == [True, False, False, True, False, False]
    assert MIN_CENTRE_V == 200


def test_masks_are_found_by_focal_length(tmp_path):
    _write_mask(tmp_path / "2173.237993_camera7_mask.png", 960)
    _write_mask(tmp_path / "2188.50836_camera1_mask.png", 500)
    (tmp_path / "notes.txt").write_text("not a mask")
    masks = RoiMasks.from_folder(tmp_path)
    path, white = masks.mask_for(2188.508360, "calib/000001.txt")  # the calib's 6-digit spelling
    assert path.name == "2188.50836_camera1_mask.png" and white.shape == (1080, 1920)
    assert white[:, :500].all() and not white[:, 500:].any()
    with pytest.raises(EvalInputError, match=r"calib/9.txt: no ROI mask for fx 1234.500000"):
        masks.mask_for(1234.5, "calib/9.txt")


def test_mask_folder_errors(tmp_path):
    with pytest.raises(EvalInputError, match="no mask images"):
        RoiMasks.from_folder(tmp_path)
    _write_mask(tmp_path / "1000_a.png", 10)
    _write_mask(tmp_path / "1000.00000_b.png", 10)
    with pytest.raises(EvalInputError, match="one mask per camera"):
        RoiMasks.from_folder(tmp_path)
    broken = tmp_path / "b"
    broken.mkdir()
    (broken / "1000_mask.jpg").write_bytes(b"\xff\xd8\xff garbage")
    with pytest.raises(EvalInputError, match="unreadable ROI mask"):
        RoiMasks.from_folder(broken).mask_for(1000.0, "x")


def test_jpeg_masks_read_as_the_official_ones(tmp_path):
    """The official masks are JPEG: large white areas stay exactly 255 inside."""
    _write_mask(tmp_path / "1000_mask.jpg", 960)
    _, white = RoiMasks.from_folder(tmp_path).mask_for(FX, "x")
    assert white[300:, 100:900].all() and not white[:, 1000:].any()


def test_both_sides_are_filtered_by_the_ground_truth_camera(tmp_path):
    _write_mask(tmp_path / "1000_camera1_mask.png", 960, grey_at=(500, 600))
    left = obj(box2d=(400, 500, 600, 600))  # centre (500, 550): white
    right = obj(box2d=(1400, 500, 1600, 600), hwl_xyz_ry=(1.5, 1.8, 4.2, 12.0, 6.0, 20.0, 0.3))  # black
    grey = obj(box2d=(400, 550, 600, 650), hwl_xyz_ry=(1.5, 1.8, 4.2, -3.0, 6.0, 20.0, 0.3))  # centre on 254
    gt = {f"{i:03d}": frame(f"{i:03d}", [left, right, grey]) for i in range(41)}
    for f in gt.values():
        f.K = K
    pred = {fid: frame(fid, [dict(left, score=0.9), dict(right, score=0.8)]) for fid in gt}
    result = evaluate(gt, pred, roi_masks=RoiMasks.from_folder(tmp_path))
    assert result["num_gt"]["Car"]["easy"] == 41  # only the left car of each frame
    assert result["AP3D"]["Car"]["strict"]["easy"] == pytest.approx(100.0)
    roi = result["roi_filter"]
    assert (roi["gt_kept"], roi["gt_dropped"], roi["pred_kept"], roi["pred_dropped"]) == (41, 82, 41, 41)
    assert roi["cameras"] == {"1000.000000": "1000_camera1_mask.png"}
    unfiltered = evaluate(gt, pred)
    assert unfiltered["num_gt"]["Car"]["easy"] == 123 and unfiltered["roi_filter"] is None


def test_ground_truth_without_intrinsics_is_named(tmp_path):
    _write_mask(tmp_path / "1000_mask.png", 960)
    gt = {"a": frame("a", [obj()])}
    with pytest.raises(EvalInputError, match="test/a.txt: no intrinsics"):
        evaluate(gt, {}, roi_masks=RoiMasks.from_folder(tmp_path))
