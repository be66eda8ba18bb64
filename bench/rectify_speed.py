"""Rectification speed: OpenCV warp vs a plain NumPy per-pixel bilinear warp, and per image end to end.

The baseline maps every target pixel back through the inverse homography and blends
its four source neighbours with NumPy (vectorised over pixels, no OpenCV). The end-to-end
figures are one row through :func:`rectify_sample` (decode, warp image / masks, labels,
encode) plus writing it as a part file, for each way of storing the rectified image
(``--content instances``, the default: only the objects' pixels, PNG; ``--content
full`` as PNG or as a second JPEG generation), with a breakdown of the default::

    nice .venv/bin/python bench/rectify_speed.py [--size 1920x1080] [--repeat 5]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from sgv3d_data.geometry.camera import Camera
from sgv3d_data.geometry.ground import cam_from_ground_from_plane
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.imageio import encode_instance_mask, encode_rgb, encode_valid_mask
from sgv3d_data.pipeline.masks import hull_masks, instance_mask_by_depth, object_depths
from sgv3d_data.pipeline.rectify import RectifyConfig, dst_pix_from_src_pix, rectify_arrays, warp_image
from sgv3d_data.pipeline.rectify_step import JPEG_QUALITY, EncodedValidMasks, rectify_sample
from sgv3d_data.pipeline.rows import decoded_image, decoded_instance_mask, decoded_valid_mask
from sgv3d_data.sample import Objects, Sample
from sgv3d_data.shards.writer import write_part


def numpy_bilinear_warp(image: np.ndarray, dst_from_src: np.ndarray, width: int, height: int) -> np.ndarray:
    """Plain twin of ``cv2.warpPerspective(..., INTER_LINEAR, BORDER_CONSTANT 0)`` (pixel centres at integers)."""
    src_from_dst = np.linalg.inv(dst_from_src)
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    p = np.stack([u, v, np.ones_like(u)], -1) @ src_from_dst.T
    x, y = p[..., 0] / p[..., 2], p[..., 1] / p[..., 2]
    x0, y0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    h, w = image.shape[:2]
    out = np.zeros((height, width, image.shape[2]), np.float64)
    for dy, dx, weight in ((0, 0, (1 - fx) * (1 - fy)), (0, 1, fx * (1 - fy)), (1, 0, (1 - fx) * fy), (1, 1, fx * fy)):
        xi, yi = x0 + dx, y0 + dy
        inside = (xi >= 0) & (xi < w) & (yi >= 0) & (yi < h)
        out += np.where(inside[..., None], image[np.clip(yi, 0, h - 1), np.clip(xi, 0, w - 1)], 0) * weight
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


def cameras(width: int, height: int) -> tuple[Camera, Camera]:
    def cam(height_m, pitch, roll, f, cx_off):
        p, r = np.deg2rad([pitch, roll])
        up = np.array([np.sin(r) * np.cos(p), -np.cos(r) * np.cos(p), -np.sin(p)])
        K = np.array([[f, 0, width / 2 + cx_off], [0, f * 1.02, height / 2 - 3.0], [0, 0, 1]])
        return Camera(K, cam_from_ground_from_plane(np.append(up, height_m)), width, height)

    return cam(6.0, 12.0, 0.8, 1.05 * width, 4.0), cam(6.2, 15.0, -1.2, 1.2 * width, -6.0)


def source_sample(src: Camera) -> Sample:
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (src.height, src.width, 3), dtype=np.uint8)
    image = np.ascontiguousarray(np.repeat(np.repeat(image[::8, ::8], 8, 0), 8, 1)[:src.height, :src.width])
    boxes = np.array([[15 + 4 * i, -6 + 1.5 * i, 0.75, 4.2, 1.8, 1.5, 0.3 * i] for i in range(8)])
    inst = instance_mask_by_depth(hull_masks(src, boxes), object_depths(src, boxes))
    proj = project_boxes(src, boxes)
    objects = Objects(category=["car"] * 8, source_category=["Car"] * 8, boxes=boxes, score=np.ones(8),
                      box2d=proj.box2d, truncated=proj.truncation, occluded=np.zeros(8))
    return Sample("src", "a", "labeled", encode_rgb(image, "jpeg"), "jpeg", src.width, src.height, src.K,
                  src.cam_from_ground, objects, instance_mask=encode_instance_mask(inst))


def best_of(repeat: int, fn) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="1920x1080")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    src, dst = cameras(width, height)
    sample = source_sample(src)
    background = Sample("bg", "b", "background", b"", "png", dst.width, dst.height, dst.K, dst.cam_from_ground)
    image = np.ascontiguousarray(np.random.default_rng(1).integers(0, 256, (height, width, 3), dtype=np.uint8))
    homography = dst_pix_from_src_pix(src, dst)
    plain = numpy_bilinear_warp(image, homography, width, height)
    diff = np.abs(warp_image(image, homography, dst).astype(int) - plain)
    configs = {
        "objects, JPEG q98 (default)": RectifyConfig(),
        "objects, PNG": RectifyConfig(image_format="png"),
        "full image, JPEG q98": RectifyConfig(content="full", image_format="jpeg"),
        "full image, PNG": RectifyConfig(content="full", image_format="png"),
    }
    e2e = {name: [] for name in configs}
    t_cv, t_np = [], []
    with tempfile.TemporaryDirectory() as tmp:
        caches = {name: EncodedValidMasks() for name in configs}  # as in rectify_shards: one per worker
        for _ in range(args.repeat):  # rounds of every measurement, so load changes hit all of them alike
            t_cv.append(best_of(1, lambda: warp_image(image, homography, dst)))
            t_np.append(best_of(1, lambda: numpy_bilinear_warp(image, homography, width, height)))
            for name, config in configs.items():
                e2e[name].append(best_of(1, lambda: write_part(
                    Path(tmp) / "part.parquet", [rectify_sample(sample, background, config, caches[name])], "bench")))
        stages = breakdown(sample, background, args.repeat, Path(tmp))
    t_cv, t_np = min(t_cv), min(t_np)
    e2e = {name: min(times) for name, times in e2e.items()}
    print(f"image {width}x{height}, {len(sample.objects)} vehicles")
    print(f"cv2.warpPerspective (bilinear)       {t_cv * 1000:9.1f} ms")
    print(f"NumPy per-pixel bilinear warp        {t_np * 1000:9.1f} ms   ratio {t_np / t_cv:6.1f}x"
          f"   (max |diff| {diff.max()}, mean {diff.mean():.3f})")
    for name, t in e2e.items():
        print(f"end to end, {name:26s} {t * 1000:9.1f} ms   = {t / t_np:.3f} of the NumPy warp alone")
    print("breakdown of the default (each stage alone, best of --repeat):")
    for name, t in stages.items():
        print(f"  {name:34s} {t * 1000:7.1f} ms")


def breakdown(sample: Sample, background: Sample, repeat: int, tmp: Path) -> dict[str, float]:
    """Seconds per stage of ``rectify_sample`` + ``write_part`` with the default config."""
    config = RectifyConfig()
    image, instance, valid = decoded_image(sample), decoded_instance_mask(sample), decoded_valid_mask(sample)
    rect = rectify_arrays(image, valid, instance, sample.objects, sample.camera, background.camera,
                          config.height_mode, config.content)
    row = rectify_sample(sample, background, config)
    return {
        "decode source JPEG": best_of(repeat, lambda: decoded_image(sample)),
        "decode source instance PNG": best_of(repeat, lambda: decoded_instance_mask(sample)),
        "warp objects + labels": best_of(repeat, lambda: rectify_arrays(
            image, valid, instance, sample.objects, sample.camera, background.camera, config.height_mode,
            config.content)),
        f"encode image {config.image_format.upper()}": best_of(
            repeat, lambda: encode_rgb(rect.image, config.image_format, JPEG_QUALITY, sparse=True)),
        "encode instance + valid PNG": best_of(repeat, lambda: (encode_instance_mask(rect.instance),
                                                                  encode_valid_mask(rect.valid))),
        "write part file": best_of(repeat, lambda: write_part(tmp / "part.parquet", [row], "bench")),
    }


if __name__ == "__main__":
    main()
