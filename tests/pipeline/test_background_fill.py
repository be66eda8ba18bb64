"""Filling the ghosts of a masked median: never-free pixels and shadows in the band next to objects."""
from __future__ import annotations

import numpy as np

from sgv3d_data.pipeline.background import BackgroundEstimate
from sgv3d_data.pipeline.background_fill import fill_ghosts


def road(value=100):
    return np.full((40, 60, 3), value, np.uint8)


def test_never_free_pixels_are_filled_from_the_road_around_them():
    image, free = road(), np.full((40, 60), 5)
    image[10:20, 20:30] = (20, 30, 200)  # a queued vehicle, in every frame
    free[10:20, 20:30] = 0
    filled = fill_ghosts(BackgroundEstimate(image, free))
    assert np.abs(filled.image.astype(int) - 100).max() <= 2  # Telea rounds
    assert filled.filled[10:20, 20:30].all() and filled.filled.sum() == 100
    assert filled.filled_fraction == 100 / (40 * 60)


def strip_of_shadow(standing: bool):
    """A dark strip in the band around objects, with a marking; ``standing``: a vehicle there never left."""
    tight = road()
    tight[25:30, 10:50] = 60     # a shadow strip beside standing vehicles ...
    tight[25:30, 30:38] = 230    # ... with a bright lane marking inside the band
    loose = road()
    free, loose_free = np.full((40, 60), 5), np.full((40, 60), 3)
    loose_free[23:32, 8:52] = 0  # the band: never free of objects and their bands
    if standing:
        free[23:25, 12:16] = 0   # a vehicle standing through every frame (already inpainted road colour)
    return BackgroundEstimate(tight, free, loose, loose_free)


def test_dark_band_pixels_far_from_a_standing_object_are_kept():
    # Without a never-free pixel in it, the band is moving traffic: dark road there is road.
    filled = fill_ghosts(strip_of_shadow(standing=False))
    assert not filled.filled.any() and np.array_equal(filled.image, strip_of_shadow(False).image)


def test_shadows_next_to_a_standing_object_are_filled_and_bright_markings_kept():
    filled = fill_ghosts(strip_of_shadow(standing=True))
    shadow = np.zeros((40, 60), bool)
    shadow[25:30, 10:50] = True
    shadow[25:30, 30:38] = False
    assert filled.filled[shadow].all()
    assert (filled.image[shadow].astype(int) >= 95).all()  # dark 60 -> about the road's 100
    assert (filled.image[25:30, 33:35] == 230).all()       # the marking (but its 2 px rim) is not a shadow
    assert not filled.filled[:20].any() and not filled.from_loose[23:32, 8:52].any()
    assert filled.filled[23:25, 12:16].all()


def test_nothing_to_fill_leaves_the_median_unchanged():
    image = np.random.default_rng(0).integers(0, 256, (30, 40, 3), dtype=np.uint8)
    filled = fill_ghosts(BackgroundEstimate(image, np.full((30, 40), 4), image, np.full((30, 40), 2)))
    assert np.array_equal(filled.image, image) and filled.filled_fraction == 0.0
