import numpy as np
import torch

from sgv3d_det.config import BevGrid, HeadConfig
from sgv3d_det.data.targets import build_head_targets, gaussian_radius
from sgv3d_det.model.head import (CenterHead, decode_head_outputs, focal_loss, nms_bev_distance,
                                  nms_bev_distance_reference)

GRID = BevGrid(x_min_m=0.0, x_max_m=51.2, y_min_m=-25.6, y_max_m=25.6, cell_m=0.8)
BOXES = np.array([[10.3, 2.1, 0.75, 4.2, 1.8, 1.5, 0.4],
                  [30.0, -7.7, 1.6, 8.0, 2.5, 3.2, -2.5],
                  [22.2, 5.5, 0.9, 0.6, 0.6, 1.75, 3.0]])
LABELS = np.array([0, 2, 4])


def _outputs_from_targets(t, num_classes):
    """Head outputs that reproduce the targets exactly (logit +/- 20 at peaks)."""
    nx, ny = GRID.shape
    heat = torch.full((1, num_classes, nx, ny), -20.0)
    reg = torch.zeros(1, 8, nx * ny)
    for m in np.flatnonzero(t.mask):
        i = t.index[m]
        heat.view(1, num_classes, -1)[0, :, i] = -20.0
        reg[0, :, i] = torch.from_numpy(t.regression[m])
    peaks = torch.from_numpy(t.heatmap == 1)
    heat[0][peaks] = 20.0
    return {"heatmap": heat, "regression": reg.reshape(1, 8, nx, ny)}


def test_targets_decode_back_to_the_boxes():
    cfg = HeadConfig(score_threshold=0.5)
    t = build_head_targets(BOXES, LABELS, GRID, len(cfg.classes))
    assert t.mask.sum() == 3 and t.heatmap.max() == 1.0
    head = CenterHead(8, cfg, GRID)
    det = head.decode(_outputs_from_targets(t, len(cfg.classes)))[0]
    order = np.argsort(det.boxes[:, 0].numpy())
    got = det.boxes.numpy()[order]
    np.testing.assert_allclose(got[:, :6], BOXES[np.argsort(BOXES[:, 0])][:, :6], atol=1e-4)
    want_yaw = BOXES[np.argsort(BOXES[:, 0])][:, 6]
    np.testing.assert_allclose(np.cos(got[:, 6] - want_yaw), 1.0, atol=1e-5)
    assert det.labels.numpy()[order].tolist() == LABELS[np.argsort(BOXES[:, 0])].tolist()


def test_objects_outside_the_grid_or_class_are_skipped():
    t = build_head_targets(np.array([[-5.0, 0, 0.75, 4, 2, 1.5, 0], [10, 0, 0.75, 4, 2, 1.5, 0]]),
                           np.array([0, -1]), GRID, 6)
    assert t.mask.sum() == 0 and t.heatmap.sum() == 0


def test_gaussian_radius_grows_with_size():
    assert gaussian_radius(10, 4, 0.1) > gaussian_radius(5, 2, 0.1) > 0


def test_focal_loss_is_lower_for_the_right_answer():
    target = torch.zeros(1, 1, 8, 8)
    target[0, 0, 3, 4] = 1.0
    good = torch.full_like(target, -8.0)
    good[0, 0, 3, 4] = 8.0
    assert focal_loss(good, target) < focal_loss(torch.zeros_like(target), target)


def test_nms_matches_plain_twin():
    torch.manual_seed(0)
    boxes = torch.rand(60, 7) * 10
    scores = torch.rand(60)
    labels = torch.randint(0, 2, (60,))
    fast = nms_bev_distance(boxes, scores, labels, 1.5).tolist()
    assert fast == nms_bev_distance_reference(boxes, scores, labels, 1.5)
    assert 0 < len(fast) < 60


def test_per_class_nms_radii_match_the_plain_twin_and_the_official_groups():
    torch.manual_seed(1)
    boxes = torch.rand(80, 7) * 8
    scores = torch.rand(80)
    labels = torch.randint(0, 6, (80,))
    radii = HeadConfig().nms_radius_m
    fast = nms_bev_distance(boxes, scores, labels, torch.tensor(radii)).tolist()
    assert fast == nms_bev_distance_reference(boxes, scores, labels, radii)
    # Official min_radius is a squared distance: car 4 -> 2 m, pedestrian 0.175 -> 0.42 m.
    assert radii[0] == radii[1] == 2.0 and abs(radii[4] - 0.4183) < 1e-4 and abs(radii[2] - 3.4641) < 1e-4
    # Two pedestrians 1 m apart both stay; two cars 1 m apart become one.
    pair = torch.tensor([[10.0, 0, 0, 1, 1, 1, 0], [11.0, 0, 0, 1, 1, 1, 0]])
    for label, kept in ((4, 2), (0, 1)):
        assert len(nms_bev_distance(pair, torch.tensor([0.9, 0.8]), torch.tensor([label, label]),
                                    torch.tensor(radii))) == kept


def test_decoding_function_works_on_plain_head_outputs():
    grid = BevGrid(x_min_m=0.0, x_max_m=16.0, y_min_m=-8.0, y_max_m=8.0, cell_m=1.0)
    heat = torch.full((1, 6, 16, 16), -9.0)
    heat[0, 4, 5, 8] = 3.0  # one pedestrian at cell (5, 8)
    reg = torch.zeros(1, 8, 16, 16)
    reg[0, 0:2, 5, 8] = 0.5
    reg[0, 7, 5, 8] = 1.0  # cos yaw = 1
    dets = decode_head_outputs(heat, reg, grid, HeadConfig())
    assert dets[0].labels.tolist() == [4]
    assert torch.allclose(dets[0].boxes[0, :2], torch.tensor([5.5, 0.5])) and dets[0].boxes[0, 6] == 0


def test_neighbour_regression_decodes_the_true_box_from_a_peak_one_cell_off():
    cfg = HeadConfig(score_threshold=0.5)
    box = BOXES[:1]
    t = build_head_targets(box, LABELS[:1], GRID, len(cfg.classes), regression_radius=1)
    assert np.count_nonzero(t.mask) == 9 and t.mask.max() == 1.0 and 0 < t.mask[t.mask > 0].min() < 1
    nx, ny = GRID.shape
    heat = torch.full((1, len(cfg.classes), nx, ny), -20.0)
    reg = torch.zeros(1, 8, nx * ny)
    for m in np.flatnonzero(t.mask):
        reg[0, :, t.index[m]] = torch.from_numpy(t.regression[m])
    i, j = int(box[0, 0] / GRID.cell_m), int((box[0, 1] - GRID.y_min_m) / GRID.cell_m)
    for di, dj in ((1, 0), (0, -1), (-1, 1)):  # the peak lands on a neighbour of the centre cell
        heat[:] = -20.0
        heat[0, LABELS[0], i + di, j + dj] = 20.0
        det = CenterHead(8, cfg, GRID).decode({"heatmap": heat, "regression": reg.reshape(1, 8, nx, ny)})[0]
        np.testing.assert_allclose(det.boxes.numpy()[0, :6], box[0, :6], atol=1e-4)
        assert abs(np.cos(float(det.boxes[0, 6]) - box[0, 6]) - 1) < 1e-6


def test_a_cell_claimed_by_two_objects_regresses_the_one_with_the_higher_weight():
    def rows(x_second):
        boxes = np.array([[10.1, 0.1, 0.75, 4.2, 1.8, 1.5, 0.0], [x_second, 0.1, 0.75, 4.2, 1.8, 1.5, 1.0]])
        t = build_head_targets(boxes, np.array([0, 0]), GRID, 6, regression_radius=1)
        return {int(t.index[m]): (float(t.mask[m]), t.regression[m]) for m in np.flatnonzero(t.mask)}

    i0, j0 = int(10.1 / 0.8), int((0.1 - GRID.y_min_m) / 0.8)
    cell = lambda i: i * GRID.shape[1] + j0  # noqa: E731
    # Centres one cell apart: each centre cell is the other's neighbour and keeps its own box (weight 1).
    near = rows(10.9)
    assert len(near) == 9 + 9 - 6
    for i, yaw in ((i0, 0.0), (i0 + 1, 1.0)):
        weight, target = near[cell(i)]
        assert weight == 1.0
        np.testing.assert_allclose(target[6:], [np.sin(yaw), np.cos(yaw)], atol=1e-6)
    # Centres two cells apart: the cell between them is one cell from each (a tie) and keeps the
    # first claim, its offset measured from its own corner.
    far = rows(11.7)
    assert len(far) == 9 + 9 - 3
    weight, target = far[cell(i0 + 1)]
    assert 0 < weight < 1 and target[0] == np.float32(10.1 / 0.8 - (i0 + 1))
    np.testing.assert_allclose(target[6:], [0.0, 1.0], atol=1e-6)
