"""Pixel-aligned night/day patch pairs around semantic objects.

A frame-level homography (from pairing) maps the day frame onto the night frame well for the
dominant planes (road, facades) but not for a sign standing in front of them at another depth:
parallax shifts it by a few pixels. ``align_object`` refines the alignment per object with a
small scale-and-translation search of the night object's appearance in the warped day frame
(normalised cross-correlation of contrast-normalised gradients, which survive the night's
non-linear tone change), and returns the composed night->day mapping and its score.

Given the whole patch window as its box, it aligns what the patch mostly shows: a traffic sign
covers under 1 % of a 128-px patch on the synthetic drive (median 0.6 % on conf/quality), and a
pair aligned on the sign alone leaves the facades and road around it, where ORB finds most of its
keypoints, off by the sign's parallax.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from night_pipeline import checks


def centred_window(cx: float, cy: float, size: int, width: int, height: int) -> tuple[int, int]:
    """Top-left corner of a ``size`` square centred on ``(cx, cy)``, moved inside the frame.

    At a border the window slides inwards instead of being padded with invented pixels.
    """
    if size > width or size > height:
        raise ValueError(f"a {size}-px patch does not fit a {width}x{height} frame")
    x0 = int(round(cx - size / 2))
    y0 = int(round(cy - size / 2))
    return min(max(x0, 0), width - size), min(max(y0, 0), height - size)


def _structure(img: np.ndarray) -> np.ndarray:
    """Contrast-normalised gradient magnitude: comparable between a night and a day image."""
    g = cv2.GaussianBlur(np.asarray(img, np.float32), (0, 0), 1.0)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)
    mag = np.sqrt(gx * gx + gy * gy)
    local = cv2.GaussianBlur(mag, (0, 0), 6.0) + 1e-3 + 0.05 * float(mag.mean())
    return mag / local


@dataclass(frozen=True)
class Alignment:
    """Night pixel -> day pixel mapping of one object, and how well it fits."""

    night_to_day: np.ndarray  # 3x3
    score: float  # peak normalised cross-correlation, in [-1, 1]
    shift_px: tuple[float, float]  # residual the starting model missed, in night pixels
    scale: float
    model: str = "frame_homography"  # or "local_similarity"


def _local_similarity(day_to_night: np.ndarray, cx: float, cy: float) -> np.ndarray:
    """The frame homography reduced to a similarity at the object (day -> night).

    A homography fitted to one plane of the frame (a facade, the road) extrapolates badly to
    an object elsewhere: its shear and perspective there are wrong, its position and local scale
    are a good start. Day and night frames of a pair are a metre or less apart, so a similarity
    is a fair local model.
    """
    inv = np.linalg.inv(day_to_night)

    def to_day(x, y):
        v = inv @ [x, y, 1.0]
        return v[:2] / v[2]

    p = to_day(cx, cy)
    jac = np.column_stack([to_day(cx + 1, cy) - p, to_day(cx, cy + 1) - p])
    s = float(np.clip(np.sqrt(abs(np.linalg.det(jac))), 0.8, 1.25))
    # night x -> day p + s (x - c); its inverse maps day onto night
    night_to_day = np.array([[s, 0, p[0] - s * cx], [0, s, p[1] - s * cy], [0, 0, 1.0]])
    return np.linalg.inv(night_to_day)


# the template around the object (``margin_px``), the translations searched (``search_px``) and
# the scales tried, with their defaults
SEARCH_DEFAULTS: dict[str, Any] = {"margin_px": 8, "search_px": 24, "scales": (0.92, 0.96, 1.0, 1.04, 1.08)}


def align_object(
    night: np.ndarray,
    day: np.ndarray,
    day_to_night: np.ndarray,
    box: tuple[int, int, int, int],
    **search: Any,
) -> Alignment:
    """Refine the day->night frame homography around the object in ``box`` (night pixels,
    ``x0, y0, x1, y1`` exclusive) and return the night->day mapping of the object's region;
    ``search``: the keys of :data:`SEARCH_DEFAULTS`.

    Two starting models are searched — the frame homography and its similarity reduction at the
    object — and the better fit is kept.
    """
    c = checks.with_defaults(SEARCH_DEFAULTS, search, "patches alignment")
    margin_px, search_px, scales = c["margin_px"], c["search_px"], c["scales"]
    h, w = night.shape[:2]
    x0, y0, x1, y1 = box
    tx0, ty0 = max(x0 - margin_px, 0), max(y0 - margin_px, 0)
    tx1, ty1 = min(x1 + margin_px, w), min(y1 + margin_px, h)
    cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
    template = _structure(night)[ty0:ty1, tx0:tx1]
    if template.size == 0 or template.std() < 1e-6:
        return Alignment(np.linalg.inv(day_to_night), -1.0, (0.0, 0.0), 1.0)
    sx0, sy0 = max(tx0 - search_px, 0), max(ty0 - search_px, 0)
    sx1, sy1 = min(tx1 + search_px, w), min(ty1 + search_px, h)
    found = []
    for name, start in (
        ("frame_homography", day_to_night),
        ("local_similarity", _local_similarity(day_to_night, cx, cy)),
    ):
        warped = cv2.warpPerspective(day, start, (w, h), flags=cv2.INTER_LINEAR)
        valid = cv2.warpPerspective(np.ones(day.shape[:2], np.uint8), start, (w, h)) > 0
        best = (-2.0, 0.0, 0.0, 1.0)
        for s in scales:
            # scale the warped day frame about the object centre, then search translations
            a = np.array([[1 / s, 0, cx - cx / s], [0, 1 / s, cy - cy / s]], np.float64)
            scaled = cv2.warpAffine(warped, a, (w, h), flags=cv2.INTER_LINEAR)
            region = _structure(scaled)[sy0:sy1, sx0:sx1]
            if region.shape[0] < template.shape[0] or region.shape[1] < template.shape[1]:
                continue
            ncc = cv2.matchTemplate(region, template, cv2.TM_CCOEFF_NORMED)
            _, peak, _, loc = cv2.minMaxLoc(ncc)
            if peak > best[0]:
                best = (peak, sx0 + loc[0] - tx0, sy0 + loc[1] - ty0, s)
        score, dx, dy, s = best
        ok_region = valid[ty0:ty1, tx0:tx1]
        if not ok_region.all():
            score = min(score, float(ok_region.mean()) * score)
        # night pixel x -> position in the warped day frame: c + s (x - c) + d
        a_full = np.array([[s, 0, (1 - s) * cx + dx], [0, s, (1 - s) * cy + dy], [0, 0, 1.0]])
        found.append(
            Alignment(np.linalg.inv(start) @ a_full, float(score), (float(dx), float(dy)), float(s), name)
        )
    return max(found, key=lambda a: a.score)


def cut_pair(
    night: np.ndarray, day: np.ndarray, night_to_day: np.ndarray, origin: tuple[int, int], size: int
) -> tuple[np.ndarray, np.ndarray, float]:
    """The night patch at ``origin = (x0, y0)`` and the day patch resampled onto it through
    ``night_to_day``; also the share of day-patch pixels that came from inside the day frame."""
    x0, y0 = origin
    night_patch = night[y0 : y0 + size, x0 : x0 + size]
    shift = np.array([[1, 0, x0], [0, 1, y0], [0, 0, 1]], np.float64)
    to_day = night_to_day @ shift  # patch pixel -> day pixel
    flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
    day_patch = cv2.warpPerspective(day, to_day, (size, size), flags=flags)
    inside = cv2.warpPerspective(np.ones(day.shape[:2], np.uint8), to_day, (size, size), flags=flags)
    return night_patch, day_patch, float(inside.mean())
