"""Decoding and measuring one frame, with the reason when it cannot be used.

Every check reads the file once: the bytes are hashed, checked for truncation by their
format's end marker, decoded by OpenCV (``IMREAD_UNCHANGED`` keeps 16-bit and colour) and
summarised. Only the summary leaves this module, never the pixels, so callers can stream.
"""

from __future__ import annotations

import hashlib
import io
import struct
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from PIL import Image

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")

# quarantine reasons (stable strings, they appear in the ingestion report)
EMPTY = "empty_file"
TRUNCATED = "truncated"
UNDECODABLE = "undecodable"
UNREADABLE = "unreadable"
MISSING = "missing_file"
SIZE_MISMATCH = "size_mismatch"
MIXED_FORMAT = "mixed_format"
DUPLICATE_ID = "duplicate_frame_id"
NO_ROW = "frame_without_metadata_row"
TOO_LARGE = "too_many_pixels"
TOO_SMALL = "too_small"
OUTSIDE = "outside_dataset"

DEFAULT_MAX_PIXELS = 50_000_000
DEFAULT_MIN_SIDE = 16  # below this ORB (8 px border each side) finds no keypoint at all
# the lowest ingestion.min_side a run accepts: pairing's ORB keeps an 8-pixel border on each side
# (a shorter side has no pixel left to detect in) and fails on a 1-pixel frame inside OpenCV's
# resize (its image pyramid), so smaller frames are quarantined, never handed on
MIN_SIDE_FLOOR = 16


class FrameError(Exception):
    """A frame that cannot be used; ``reason`` is one of the module's reason strings."""

    def __init__(self, reason: str, detail: str = ""):
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason
        self.detail = detail


@dataclass(frozen=True)
class FrameStats:
    """What ingestion records about one decoded frame."""

    width: int
    height: int
    channels: int
    bit_depth: int
    mean_luminance: float
    sharpness: float
    content_hash: str


def _image_format(data: bytes) -> str | None:
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return "png"
    if data[:3] == b"\xff\xd8\xff":
        return "jpeg"
    if data[:2] == b"BM":
        return "bmp"
    if data[:4] in (b"II*\x00", b"MM\x00*"):
        return "tiff"
    return None


def check_complete(data: bytes) -> None:
    """Raise :class:`FrameError` when the bytes are not a whole PNG/JPEG/BMP/TIFF file.

    Decoders are lenient (libjpeg fills a cut JPEG with grey), so truncation is detected from
    the format's own structure: PNG's ``IEND`` chunk, JPEG's end-of-image marker, BMP's
    declared file size.
    """
    if not data:
        raise FrameError(EMPTY, "zero bytes")
    kind = _image_format(data)
    if kind is None:
        raise FrameError(UNDECODABLE, "not a PNG, JPEG, BMP or TIFF file (unknown signature)")
    if kind == "png" and b"IEND" not in data[-16:]:
        raise FrameError(TRUNCATED, "PNG without its IEND chunk")
    if kind == "jpeg" and b"\xff\xd9" not in data[-64:]:
        raise FrameError(TRUNCATED, "JPEG without its end-of-image marker")
    if kind == "bmp":
        declared = struct.unpack("<I", data[2:6])[0] if len(data) >= 6 else 0
        if len(data) < 54 or (declared and len(data) < declared):
            raise FrameError(TRUNCATED, f"BMP of {len(data)} bytes, header declares {declared}")


def declared_size(data: bytes) -> tuple[int, int] | None:
    """``(width, height)`` the file's header declares, read without decoding any pixel.

    PNG's IHDR is read here; the other formats through Pillow's lazy ``Image.open`` (header
    only). ``None`` when the header cannot be read (the decoder then says why).
    """
    if data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) >= 24 and data[12:16] == b"IHDR":
        return struct.unpack(">II", data[16:24])
    try:
        with Image.open(io.BytesIO(data)) as img:
            return img.size
    except Image.DecompressionBombError as exc:  # Pillow's own ceiling, far above ours
        raise FrameError(TOO_LARGE, str(exc)) from exc
    except Exception:  # noqa: BLE001  (any header Pillow cannot parse: OpenCV decides)
        return None


def check_pixels(data: bytes, max_pixels: int) -> None:
    """Raise :class:`FrameError` (``too_many_pixels``) when the header declares more than
    ``max_pixels``: a small file may declare a huge image, and decoding it would take the
    memory of thousands of frames."""
    size = declared_size(data)
    if size is not None and size[0] * size[1] > max_pixels:
        raise FrameError(
            TOO_LARGE,
            f"declares {size[0]}x{size[1]} = {size[0] * size[1]:,} pixels, "
            f"more than ingestion.max_pixels={max_pixels:,}",
        )


def to_gray(img: np.ndarray) -> np.ndarray:
    """The single-channel image of an OpenCV image of any channel count, at its own depth."""
    if img.ndim == 3:
        if img.shape[2] == 4:
            return cv2.cvtColor(img, cv2.COLOR_BGRA2GRAY)
        if img.shape[2] == 3:
            return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
        return np.ascontiguousarray(img[..., 0])
    return img


def measure(img: np.ndarray, content_hash: str) -> FrameStats:
    """Size, depth, mean luminance (0..1) and sharpness (variance of the Laplacian of the
    0..1 grayscale image, so it does not depend on bit depth) of a decoded image.

    Both are computed on the image at its own depth and rescaled (the Laplacian is linear):
    a 0..1 float copy of a 2448x2048 frame would be 20 MB more to allocate and fault in per frame.
    """
    gray = to_gray(img)
    scale = float(np.iinfo(gray.dtype).max) if np.issubdtype(gray.dtype, np.integer) else 1.0
    mean = cv2.mean(gray)[0] / scale
    lap_std = cv2.meanStdDev(cv2.Laplacian(gray, cv2.CV_32F))[1][0, 0] / scale
    return FrameStats(
        width=int(img.shape[1]),
        height=int(img.shape[0]),
        channels=int(img.shape[2]) if img.ndim == 3 else 1,
        bit_depth=int(img.dtype.itemsize * 8),
        mean_luminance=float(mean),
        sharpness=float(lap_std**2),
        content_hash=content_hash,
    )


def decode_bytes(data: bytes, max_pixels: int = DEFAULT_MAX_PIXELS) -> np.ndarray:
    """Decode image bytes (any depth, any channels); raise :class:`FrameError` when impossible
    or when the header declares more than ``max_pixels``."""
    check_complete(data)
    check_pixels(data, max_pixels)
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None or img.size == 0:
        raise FrameError(UNDECODABLE, "the decoder could not read it")
    return img


def read_bytes(path: Path) -> bytes:
    """The file's bytes; :class:`FrameError` when it is missing or cannot be read."""
    try:
        return Path(path).read_bytes()
    except FileNotFoundError as exc:
        raise FrameError(MISSING, str(path)) from exc
    except (PermissionError, IsADirectoryError, OSError) as exc:
        raise FrameError(UNREADABLE, f"{type(exc).__name__}: {exc}") from exc


def inspect_frame(
    path: Path, max_pixels: int = DEFAULT_MAX_PIXELS, min_side: int = DEFAULT_MIN_SIDE
) -> FrameStats:
    """Read, hash, check, decode and measure one frame file."""
    data = read_bytes(path)
    digest = hashlib.sha256(data).hexdigest()
    img = decode_bytes(data, max_pixels)
    if min(img.shape[:2]) < min_side:
        raise FrameError(
            TOO_SMALL, f"{img.shape[1]}x{img.shape[0]}, a side below ingestion.min_side={min_side}"
        )
    return measure(img, digest)
