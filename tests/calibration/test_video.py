"""Frame sources: a video read out of order (seek back, decode forward) and a frame folder."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from sgv3d_data.video import VideoError, open_source


def grey_video(path, levels, size=(64, 48)):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 5, size)
    for level in levels:
        writer.write(np.full((size[1], size[0], 3), level, np.uint8))
    writer.release()


def test_frames_come_back_in_any_order(tmp_path):
    levels = [20 * k for k in range(10)]
    grey_video(tmp_path / "v.avi", levels)
    source = open_source(tmp_path / "v.avi")
    assert (source.count, source.fps, source.width, source.height) == (10, 5.0, 64, 48)
    for index in (7, 2, 3, 9, 0):
        assert abs(int(np.median(source.read(index))) - levels[index]) <= 3
    assert [abs(int(np.median(f)) - levels[i]) <= 3 for i, f in source.frames([1, 4, 8])] == [True] * 3
    with pytest.raises(VideoError, match="cannot decode frame 12"):
        source.read(12)


def test_a_frame_folder_in_name_order(tmp_path):
    for name, level in (("b.png", 200), ("a.jpg", 100), ("c.png", 50)):
        cv2.imwrite(str(tmp_path / name), np.full((12, 16, 3), level, np.uint8))
    (tmp_path / "notes.txt").write_text("not a frame")
    source = open_source(tmp_path, folder_fps=2.0)
    assert [p.name for p in source.files] == ["a.jpg", "b.png", "c.png"] and source.duration_s == 1.5
    assert int(np.median(source.read(1))) == 200
    cv2.imwrite(str(tmp_path / "d.png"), np.zeros((10, 16, 3), np.uint8))
    with pytest.raises(VideoError, match="d.png: frame is 16x10"):
        open_source(tmp_path).read(3)


def test_empty_folder_and_missing_path(tmp_path):
    with pytest.raises(VideoError, match="holds no"):
        open_source(tmp_path)
    with pytest.raises(VideoError, match="no such video"):
        open_source(tmp_path / "nothing.mp4")
