"""Image bytes <-> arrays. Colour images are (H, W, 3) uint8 **RGB**; masks are 2D.

Encoded bytes are kept as they came from the dataset (no re-encoding on import);
:func:`sniff_format` tells JPEG from PNG by magic number.
"""
from __future__ import annotations

import cv2
import numpy as np

from sgv3d_data.errors import DataError


class ImageDecodeError(DataError):
    """Bytes that are not a decodable JPEG/PNG image (truncated, empty, another format)."""


def sniff_format(data: bytes) -> str:
    """``"jpeg"`` or ``"png"`` from the magic bytes; raise ImageDecodeError otherwise."""
    if data[:3] == b"\xff\xd8\xff":
        return "jpeg"
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return "png"
    raise ImageDecodeError("not a JPEG or PNG file (unknown magic bytes)")


def decode_rgb(data: bytes) -> np.ndarray:
    """Decode JPEG/PNG bytes to (H, W, 3) uint8 RGB; raise ImageDecodeError when corrupt.

    A JPEG must end with its EOI marker: OpenCV decodes truncated JPEGs silently
    with grey bottoms, which would poison a background median.
    """
    fmt = sniff_format(data)
    if fmt == "jpeg" and data.rstrip(b"\x00")[-2:] != b"\xff\xd9":
        raise ImageDecodeError("truncated JPEG (no end-of-image marker)")
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise ImageDecodeError(f"corrupt {fmt.upper()} data")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def image_size(data: bytes) -> tuple[int, int]:
    """(width, height) of encoded bytes, decoding them fully (which also validates them)."""
    img = decode_rgb(data)
    return img.shape[1], img.shape[0]


def encode_rgb(image: np.ndarray, fmt: str = "png", quality: int = 95, *, sparse: bool = False) -> bytes:
    """Encode an (H, W, 3) uint8 RGB image as PNG or JPEG bytes.

    ``sparse``: the image is mostly zeros (rectified objects alone): PNG without row
    filters and with run-length deflate, about 3x faster to encode at full HD; JPEG
    without chroma subsampling, so the black around the objects does not bleed into them.
    """
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"image must be (H, W, 3) uint8, got {image.shape} {image.dtype}")
    bgr = cv2.cvtColor(image, cv2.COLOR_RGB2BGR)
    params = [cv2.IMWRITE_JPEG_QUALITY, quality] if fmt == "jpeg" else [cv2.IMWRITE_PNG_COMPRESSION, 1]
    if sparse and fmt == "png":
        params += [cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_NONE,
                   cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_RLE]
    elif sparse:
        params += [cv2.IMWRITE_JPEG_SAMPLING_FACTOR, cv2.IMWRITE_JPEG_SAMPLING_FACTOR_444]
    ok, buf = cv2.imencode(".jpg" if fmt == "jpeg" else ".png", bgr, params)
    if not ok:
        raise ValueError(f"could not encode image as {fmt}")
    return buf.tobytes()


def _encode_png(single_channel: np.ndarray) -> bytes:
    # Masks are long runs of equal values: PNG's row filters gain nothing and cost 6x the time.
    ok, buf = cv2.imencode(".png", single_channel, [cv2.IMWRITE_PNG_COMPRESSION, 1,
                                                    cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_NONE])
    if not ok:
        raise ValueError("could not encode mask as PNG")
    return buf.tobytes()


def _decode_single_channel(data: bytes, what: str) -> np.ndarray:
    mask = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if mask is None or mask.ndim != 2:
        raise ImageDecodeError(f"{what} is not a single-channel PNG")
    return mask


def encode_instance_mask(mask: np.ndarray) -> bytes:
    """(H, W) integer instance ids (0 = background, k = object k-1) -> 16-bit PNG bytes."""
    if mask.ndim != 2 or mask.max(initial=0) > 65535 or mask.min(initial=0) < 0:
        raise ValueError("instance mask must be 2D with ids in [0, 65535]")
    return _encode_png(mask.astype(np.uint16, copy=False))


def decode_instance_mask(data: bytes) -> np.ndarray:
    """16-bit PNG bytes -> (H, W) uint16 instance ids."""
    return _decode_single_channel(data, "instance mask").astype(np.uint16, copy=False)


def encode_valid_mask(mask: np.ndarray) -> bytes:
    """(H, W) bool -> 8-bit PNG bytes, 255 where pixels are real image content."""
    return _encode_png(np.where(mask, np.uint8(255), np.uint8(0)))  # uint8 throughout (no int64 temporary)


def decode_valid_mask(data: bytes) -> np.ndarray:
    """8-bit PNG bytes -> (H, W) bool."""
    return _decode_single_channel(data, "valid mask") > 127


def _jpeg_size(data: bytes) -> tuple[int, int]:
    """(width, height) from the first SOF marker of a JPEG stream."""
    i = 2
    while i + 9 < len(data):
        if data[i] != 0xFF:
            raise ImageDecodeError("corrupt JPEG (bad marker sequence)")
        marker = data[i + 1]
        if marker == 0xFF:  # fill byte
            i += 1
            continue
        length = int.from_bytes(data[i + 2:i + 4], "big")
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            height = int.from_bytes(data[i + 5:i + 7], "big")
            width = int.from_bytes(data[i + 7:i + 9], "big")
            return width, height
        i += 2 + length
    raise ImageDecodeError("corrupt JPEG (no frame header)")


def probe_image(data: bytes) -> tuple[str, int, int]:
    """Check an encoded image's structure without decoding it: ``(format, width, height)``.

    Checks the magic bytes, the header and the end marker (JPEG EOI, PNG IEND), which
    catches empty, truncated and non-image files at a fraction of a decode's cost.
    Pixel-level damage inside an intact container is found only by :func:`decode_rgb`.
    """
    if not data:
        raise ImageDecodeError("empty file")
    fmt = sniff_format(data)
    if fmt == "jpeg":
        if data.rstrip(b"\x00")[-2:] != b"\xff\xd9":
            raise ImageDecodeError("truncated JPEG (no end-of-image marker)")
        width, height = _jpeg_size(data)
    else:
        if len(data) < 33 or data[12:16] != b"IHDR" or b"IEND" not in data[-12:]:
            raise ImageDecodeError("truncated or corrupt PNG (missing IHDR/IEND)")
        width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    if width <= 0 or height <= 0:
        raise ImageDecodeError(f"image header gives size {width}x{height}")
    return fmt, width, height
