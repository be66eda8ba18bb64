"""Box-prompted instance masks of one image: a segmenter's masks made into a visible-instance mask.

All arrays are in one camera (pixel frame of ``docs/conventions.md``): the image
(H, W, 3) uint8, objects with 2D boxes (N, 4) xyxy pixels and ground-frame 3D boxes.
The segmenter's masks (N, H, W) bool are clipped to each object's 2D box; where masks
overlap the nearer object wins (:func:`~sgv3d_data.pipeline.masks.instance_mask_by_depth`),
so the (H, W) uint16 instance mask (id k = object k - 1) holds what is visible of each.
Objects with visible pixels get their 2D box from them; every object in view gets its
occlusion level from the share of its projected-cuboid hull that nearer objects' hulls
leave visible (an amodal measure that does not depend on whether a segmenter returns
whole or visible silhouettes), or its label's level when that is higher (a label also
knows what scenery hides). Objects keep their rows either way.
"""
from __future__ import annotations

import numpy as np

from sgv3d_data.pipeline.masks import (
    box_rectangle_mask,
    boxes_from_instance,
    hull_masks,
    instance_mask_by_depth,
    object_depths,
    occlusion_level,
)
from sgv3d_data.pipeline.segmenters import Segmenter, checked_segmentation
from sgv3d_data.sample import Objects


def segment_arrays(segmenter: Segmenter, image, objects: Objects, camera, background=None):
    """Run ``segmenter`` on one image: returns ``(instance (H, W) uint16, objects, scores (N,))``.

    ``objects`` come back with 2D boxes and occlusion levels from the visible masks.
    Raises SegmenterError when the segmenter's output has the wrong shape.
    """
    h, w = image.shape[:2]
    n = len(objects)
    result = checked_segmentation(
        segmenter.segment(image, objects.box2d, boxes3d=objects.boxes, camera=camera, background=background),
        n, h, w, segmenter.name)
    masks = result.masks & np.stack([box_rectangle_mask(b, h, w) for b in objects.box2d]) if n else result.masks
    depths = object_depths(camera, objects.boxes)
    instance = instance_mask_by_depth(masks, depths)
    box2d, visible = boxes_from_instance(instance, n)
    hulls = hull_masks(camera, objects.boxes)
    _, hull_visible = boxes_from_instance(instance_mask_by_depth(hulls, depths), n)
    hull_full = hulls.reshape(n, h * w).sum(axis=1)
    out = objects.replace(
        box2d=np.where((visible > 0)[:, None], box2d, objects.box2d),
        occluded=np.where(hull_full > 0, np.maximum(objects.occluded, occlusion_level(hull_visible, hull_full)),
                          objects.occluded),
    )
    return instance, out, result.scores
