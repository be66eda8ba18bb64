"""Whole instances only: occluders found in the source, border cuts, and compose skipping what is not whole."""
from __future__ import annotations

import numpy as np

from sgv3d_data.geometry.camera import Camera
from sgv3d_data.pipeline.completeness import UNPASTEABLE, cut_inside_target, source_occluders
from sgv3d_data.pipeline.compose import ComposeConfig, SourceLayer, compose_layers
from sgv3d_data.pipeline.masks import object_depths
from sgv3d_data.pipeline.rectify import rectify_arrays

from .toy_world import CAM, render, toy_sample

CAMERA = Camera(CAM.K, CAM.cam_from_ground, CAM.width, CAM.height)
NEAR = [14.0, 0.0, 0.75, 4.2, 1.8, 1.5, 0.0]
FAR = [20.0, 0.6, 0.75, 4.2, 1.8, 1.5, 0.0]  # behind NEAR, partly hidden by it
ALONE = [22.0, -6.0, 0.75, 4.2, 1.8, 1.5, 0.3]


def scene(boxes, occluded=None):
    colours = [(200, 40, 40), (40, 200, 40), (40, 40, 200)][:len(boxes)]
    image, instance = render(CAM, boxes, colours, ground=False)
    objects = toy_sample("x", CAM, boxes, colours).objects
    if occluded is not None:
        objects = objects.replace(occluded=occluded)
    return image, instance, objects


def pixel_boxes(instance, n):
    out = np.full((n, 4), np.nan)
    for k in range(n):
        v, u = np.nonzero(instance == k + 1)
        if len(v):
            out[k] = (u.min(), v.min(), u.max(), v.max())
    return out


def test_the_nearer_object_is_the_occluder_and_an_unexplained_occlusion_cannot_be_pasted():
    _, instance, objects = scene([NEAR, FAR, ALONE], occluded=[0, 1, 1])
    level0 = source_occluders(instance, objects.replace(occluded=[0, 0, 0]), CAMERA, pixel_boxes(instance, 3))
    assert level0 == [[], [0], []]
    assert (instance == 2).sum() > 0  # FAR is partly visible
    occ = source_occluders(instance, objects, CAMERA, pixel_boxes(instance, 3))
    assert occ[0] == [] and occ[1] == [UNPASTEABLE, 0]  # labelled occluded: scenery may hide it too
    assert occ[2] == [UNPASTEABLE]  # labelled occluded, no object in front of it: scenery


def layer_with(boxes, occluders, cut=None):
    image, instance, objects = scene(boxes)
    return SourceLayer(image, np.ones(instance.shape, bool), instance, objects, object_depths(CAMERA, objects.boxes),
                       occluders, cut)


def test_an_instance_whose_occluder_is_not_pasted_is_skipped_and_counted():
    background, _ = render(CAM)
    # the second NEAR is refused by the gates (the same car stands there first); FAR, which it hid, has a hole
    blocker = layer_with([NEAR], [[]])
    pair = layer_with([NEAR, FAR], [[], [0]])
    whole = compose_layers(background, [blocker, pair], ComposeConfig(t_iou=1.0))
    assert whole.placed == [(0, 0)] and whole.rejected_iou + whole.rejected_bev == 1
    assert whole.skipped_hole == 1 and whole.skipped_cut == 0
    paper = compose_layers(background, [blocker, pair], ComposeConfig(t_iou=1.0, whole_instances=False))
    assert sorted(paper.placed) == [(0, 0), (1, 1)] and paper.skipped_hole == 0
    # pasted together, both are whole
    together = compose_layers(background, [pair], ComposeConfig(t_iou=1.0))
    assert sorted(together.placed) == [(0, 0), (0, 1)] and together.skipped_hole == 0
    hidden = compose_layers(background, [layer_with([ALONE], [[UNPASTEABLE]])], ComposeConfig())
    assert hidden.placed == [] and hidden.skipped_hole == 1


def test_a_border_cut_instance_is_skipped():
    background, _ = render(CAM)
    cut = compose_layers(background, [layer_with([ALONE], [[]], np.array([True]))], ComposeConfig())
    assert cut.placed == [] and cut.skipped_cut == 1
    kept = compose_layers(background, [layer_with([ALONE], [[]], np.array([False]))], ComposeConfig())
    assert kept.placed == [(0, 0)] and kept.skipped_cut == 0


def test_cut_inside_target_only_where_the_source_border_lands_inside():
    instance = np.zeros((40, 60), np.uint16)
    instance[10:20, 0:8] = 1  # runs off the left border
    instance[10:20, 30:40] = 2  # well inside
    valid = np.ones(instance.shape, bool)
    same = np.repeat(np.eye(3)[None], 2, axis=0)
    shifted = same.copy()
    shifted[:, 0, 2] = 15.0  # the source's left border lands 15 px inside the target
    assert cut_inside_target(instance, valid, same, [0, 1], 60, 40).tolist() == [False, False]
    assert cut_inside_target(instance, valid, shifted, [0, 1], 60, 40).tolist() == [True, False]
    valid[:, 36:] = False  # an invalid (rectified) border through object 2
    assert cut_inside_target(instance, valid, same, [0, 1], 60, 40).tolist() == [False, True]


def test_rectify_records_occluders_and_cuts_of_the_kept_objects():
    image, instance, objects = scene([NEAR, FAR], occluded=[0, 1])
    rect = rectify_arrays(image, np.ones(instance.shape, bool), instance, objects, CAMERA, CAMERA, "ray", "instances")
    assert rect.kept.tolist() == [0, 1]
    assert rect.occluders == [[], [UNPASTEABLE, 0]] and rect.cut.tolist() == [False, False]
