"""Regression: a pseudo-labelled frame in which the teacher found nothing segments to an empty mask."""
from __future__ import annotations

import numpy as np

from sgv3d_data.pipeline.segment import segment_arrays
from sgv3d_data.pipeline.segmenters.registry import create_segmenter
from sgv3d_data.sample import Objects


def test_frame_without_objects_gives_an_empty_instance_mask(make_sample):
    sample = make_sample("empty", n_objects=0)
    image = np.zeros((sample.height, sample.width, 3), np.uint8)
    instance, objects, scores = segment_arrays(create_segmenter("hull"), image, Objects(), sample.camera)
    assert instance.shape == (sample.height, sample.width) and not instance.any()
    assert len(objects) == 0 and len(scores) == 0
