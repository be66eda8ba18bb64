"""Background extraction: the per-pixel temporal median of a fixed camera's frames.

Frames are (T, H, W, 3) uint8 RGB, optionally with (T, H, W) bool *object masks*
(True = the pixel shows an object in that frame). The median is taken band by band of
image rows from a disk-backed :class:`FrameStack`, so peak memory is one band
(``band_bytes``) plus the output, whatever T is.

Median definition (both paths): the *lower* median, the ``(n - 1) // 2``-th smallest of
the n values a pixel takes (n = T, or the number of frames where it is free). For odd n
this is the usual median; for even n it is the smaller middle value, so the result is
always one of the observed values.

Masked median: pixels inside an object in a frame are left out of that pixel's median;
a pixel never free falls back to the plain median of all its values. With a *shadow
band* (the pixels within some distance of a frame's objects, where their shadows fall)
a second, looser median leaves the band out too; :mod:`sgv3d_data.pipeline.background_fill`
combines the two and fills what neither can see from the surrounding road.
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: Bytes of sample data per band the median works on (a band of rows of all frames).
DEFAULT_BAND_BYTES = 16 * 1024 * 1024


@dataclass(frozen=True)
class BackgroundConfig:
    """How ``ssdg extract-bg`` builds each camera's background.

    Attributes:
        max_frames: at most this many frames per camera, sampled evenly over its sequence.
        mask_objects: leave pixels inside labelled / pseudo-labelled objects out of the median.
        dilate_px: grow each object's mask by this many pixels before masking.
        mask_score: mask only objects with at least this score (0 = every object).
        fill: fill never-free pixels and shadows in the band next to objects from the
            surrounding road (needs ``mask_objects``; see ``background_fill``).
        shadow_band: width of the shadow band around each frame's object mask, as a
            fraction of the image width (0.03: 19 px at 640 wide).
        band_bytes: working-set budget of one band of the median (bytes).
        foreground_iterations: rounds of masking the median with the frames' own foreground
            (``background_foreground``; 0: only the teacher's objects are masked, as in the paper).
        busy_share: pixels foreground in at least this share of the frames get their road
            predicted from the pixels around them (``background_foreground``).
    """

    max_frames: int = 200
    mask_objects: bool = True
    dilate_px: int = 3
    mask_score: float = 0.0
    fill: bool = True
    shadow_band: float = 0.03
    band_bytes: int = DEFAULT_BAND_BYTES
    foreground_iterations: int = 2
    busy_share: float = 0.25

    def __post_init__(self):
        if self.max_frames < 1:
            raise ValueError(f"max_frames must be >= 1, got {self.max_frames}")
        if self.dilate_px < 0:
            raise ValueError(f"dilate_px must be >= 0, got {self.dilate_px}")
        if not 0.0 <= self.mask_score <= 1.0:
            raise ValueError(f"mask_score must be in [0, 1], got {self.mask_score}")
        if not 0.0 <= self.shadow_band < 0.5:
            raise ValueError(f"shadow_band must be in [0, 0.5), got {self.shadow_band}")
        if self.foreground_iterations < 0:
            raise ValueError(f"foreground_iterations must be >= 0, got {self.foreground_iterations}")
        if not 0.0 < self.busy_share <= 1.0:
            raise ValueError(f"busy_share must be in (0, 1], got {self.busy_share}")

    def shadow_band_px(self, width: int) -> int:
        """The shadow band's width in pixels for images ``width`` pixels wide.

        >>> BackgroundConfig().shadow_band_px(640)
        19
        """
        return int(self.shadow_band * width)


def evenly_sampled(count: int, max_count: int) -> np.ndarray:
    """Indices of ``min(count, max_count)`` items spread evenly over ``range(count)``, first and last included.

    >>> evenly_sampled(10, 4).tolist()
    [0, 3, 6, 9]
    """
    if count <= max_count:
        return np.arange(count)
    return np.unique(np.round(np.linspace(0, count - 1, max_count)).astype(int))


#: Codes of the stored masks: a pixel is free, in the shadow band of an object, or inside one.
FREE, SHADOW_BAND, OBJECT = 0, 1, 2


class FrameStack:
    """Frames (T, H, W, 3) uint8 and mask codes (T, H, W) uint8 in temporary files on disk.

    ``with FrameStack(T, H, W, with_masks=True) as stack: stack.put(t, frame, mask, shadow)``;
    :meth:`band` reads rows ``r0:r1`` of every frame back. Each pixel's code is ``OBJECT``
    inside the object mask, else ``SHADOW_BAND`` inside the shadow band, else ``FREE``
    (:meth:`put_codes` may add higher bits: any code above ``SHADOW_BAND`` is left out of
    the median, any code but ``FREE`` out of the loose one).
    Plain file I/O (``os.pwrite`` / ``os.preadv``) rather than a memory map, so the data
    never counts toward the process's resident memory; only the band being reduced does.
    The files are removed on exit.
    """

    def __init__(self, frames: int, height: int, width: int, *, with_masks: bool, tmp_dir=None):
        self._dir = tempfile.TemporaryDirectory(prefix="sgv3d-bg-", dir=tmp_dir)
        root = Path(self._dir.name)
        self.shape = (frames, height, width)
        self.with_masks = with_masks
        self.with_shadow_bands = False  # set by the first put() with a shadow band
        self._frames = os.open(root / "frames.u8", os.O_RDWR | os.O_CREAT, 0o600)
        self._masks = os.open(root / "masks.u8", os.O_RDWR | os.O_CREAT, 0o600) if with_masks else None

    def put(self, t: int, frame: np.ndarray, mask: np.ndarray | None = None, shadow: np.ndarray | None = None) -> None:
        """Store frame ``t`` (H, W, 3) uint8 and, with masks, its object mask and shadow band (H, W) bool."""
        _, h, w = self.shape
        if frame.shape != (h, w, 3) or frame.dtype != np.uint8:
            raise ValueError(f"frame {t} is {frame.shape} {frame.dtype}, expected {(h, w, 3)} uint8")
        os.pwrite(self._frames, np.ascontiguousarray(frame).data, t * h * w * 3)
        if self._masks is not None:
            code = np.zeros((h, w), np.uint8)
            if shadow is not None:
                code[shadow] = SHADOW_BAND
                self.with_shadow_bands = True
            if mask is not None:
                code[mask] = OBJECT
            os.pwrite(self._masks, code.data, t * h * w)

    def frame(self, t: int) -> tuple[np.ndarray, np.ndarray | None]:
        """Frame ``t`` (H, W, 3) uint8 and its mask codes (H, W) uint8 (None without masks)."""
        _, h, w = self.shape
        frame = np.empty((h, w, 3), np.uint8)
        os.preadv(self._frames, [frame.data], t * h * w * 3)
        if self._masks is None:
            return frame, None
        codes = np.empty((h, w), np.uint8)
        os.preadv(self._masks, [codes.data], t * h * w)
        return frame, codes

    def put_codes(self, t: int, codes: np.ndarray) -> None:
        """Replace the mask codes (H, W) uint8 of frame ``t`` (needs masks)."""
        _, h, w = self.shape
        if codes.shape != (h, w) or codes.dtype != np.uint8:
            raise ValueError(f"codes of frame {t} are {codes.shape} {codes.dtype}, expected {(h, w)} uint8")
        os.pwrite(self._masks, np.ascontiguousarray(codes).data, t * h * w)

    def band(self, r0: int, r1: int) -> tuple[np.ndarray, np.ndarray | None]:
        """Rows ``r0:r1`` of every frame: ``(frames (T, b, W, 3) uint8, mask codes (T, b, W) uint8 or None)``."""
        t, h, w = self.shape
        frames = np.empty((t, r1 - r0, w, 3), np.uint8)
        masks = np.empty((t, r1 - r0, w), np.uint8) if self._masks is not None else None
        for i in range(t):
            os.preadv(self._frames, [frames[i].data], (i * h + r0) * w * 3)
            if masks is not None:
                os.preadv(self._masks, [masks[i].data], (i * h + r0) * w)
        return frames, masks

    def __enter__(self) -> "FrameStack":
        return self

    def __exit__(self, *exc) -> None:
        os.close(self._frames)
        if self._masks is not None:
            os.close(self._masks)
        self._dir.cleanup()


def band_rows(frames: int, width: int, band_bytes: int) -> int:
    """Image rows per band of ``frames`` frames ``width`` wide within ``band_bytes`` of working set."""
    # Working set per image row: the band, one boolean comparison and the mask, each T x W x 3 bytes.
    return max(1, band_bytes // max(1, frames * width * 3 * 3))


def lower_median_uint8(values: np.ndarray, free: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Lower median over axis 0 of (T, ...) uint8 ``values``, optionally only where ``free`` (T, ...) is True.

    Bitwise selection instead of sorting: the k-th smallest value v (k = (n - 1) // 2 of
    the n counted values) is the largest c with ``#{values < c} <= k``, found one bit at
    a time from the most significant, i.e. 8 counting passes over the values. Returns
    the median (...) uint8 and n (...); where n = 0 the plain lower median of all T values
    is used.
    """
    t = values.shape[0]
    counted = None
    if free is None:
        n = np.full(values.shape[1:], t, np.int64)
    else:
        free = np.broadcast_to(free, values.shape)
        n = np.count_nonzero(free, axis=0)
        counted = free | (n == 0)  # (T, ...): never-free pixels count every frame
    k = np.where(n > 0, (n - 1) // 2, (t - 1) // 2)
    count_dtype = np.uint8 if t < 256 else np.uint16  # summing bytes is ~10x faster than count_nonzero
    result = np.zeros(values.shape[1:], np.uint8)
    below = np.empty(values.shape, bool)  # (T, ...)
    for bit in range(7, -1, -1):
        candidate = result | np.uint8(1 << bit)
        np.less(values, candidate, out=below)
        if counted is not None:
            below &= counted
        count = below.view(np.uint8).sum(axis=0, dtype=count_dtype)
        result = np.where(count <= k, candidate, result)
    return result, n


@dataclass(frozen=True)
class BackgroundEstimate:
    """A background and how it was obtained.

    Attributes:
        image: (H, W, 3) uint8 RGB, the (masked) median.
        free_frames: (H, W) number of frames in which each pixel was free of objects (T without masks).
        loose_image: (H, W, 3) uint8 median leaving shadow bands out too (None without masks).
        loose_free_frames: (H, W) frames in which each pixel was free of objects and their bands.
    """

    image: np.ndarray
    free_frames: np.ndarray
    loose_image: np.ndarray | None = None
    loose_free_frames: np.ndarray | None = None

    @property
    def never_free_fraction(self) -> float:
        """Share of pixels covered by an object in every frame (plain median used there)."""
        return float((self.free_frames == 0).mean())


def temporal_median(stack: FrameStack, *, use_masks: bool = True, band_bytes: int = DEFAULT_BAND_BYTES) -> BackgroundEstimate:
    """Per-pixel lower median over time of ``stack``, masked where the stack has masks and ``use_masks``.

    Works on bands of image rows: each band (T, b, W, 3) is read from disk and reduced
    by :func:`lower_median_uint8`; masked, twice: leaving out ``OBJECT`` pixels, and
    leaving out ``OBJECT`` and ``SHADOW_BAND`` pixels (the loose median, when the stack
    has shadow bands).
    """
    t, h, w = stack.shape
    masked = use_masks and stack.with_masks
    with_loose = masked and stack.with_shadow_bands
    out = np.empty((h, w, 3), np.uint8)
    free_frames = np.full((h, w), t, np.int64)
    loose = np.empty((h, w, 3), np.uint8) if with_loose else None
    loose_free = np.full((h, w), t, np.int64) if with_loose else None
    rows = band_rows(t, w, band_bytes)
    for r0 in range(0, h, rows):
        r1 = min(h, r0 + rows)
        band, codes = stack.band(r0, r1)  # (T, b, W, 3), (T, b, W)
        free = (codes < OBJECT)[..., None] if masked else None  # (T, b, W, 1)
        out[r0:r1], n = lower_median_uint8(band, free)
        free_frames[r0:r1] = n[..., 0]
        if with_loose:
            loose[r0:r1], n = lower_median_uint8(band, (codes == FREE)[..., None])
            loose_free[r0:r1] = n[..., 0]
    return BackgroundEstimate(out, free_frames, loose, loose_free)
