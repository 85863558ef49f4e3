"""Cutting test patches out of converted frames and putting converted patches back into night frames.

The global methods convert whole frames; :func:`crop_patches` cuts them at the test patches' positions
(``patch_x0``, ``patch_y0`` and ``size`` of the ``patches`` index), so every method is compared on the same
pixels. The proposed method converts patches; :func:`paste_patches` writes them back into the night frame
to make its converted frame.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


def _check_window(frame: np.ndarray, origin: tuple[int, int], shape: tuple[int, int], i: int) -> None:
    (x0, y0), (h, w) = origin, shape
    if x0 < 0 or y0 < 0 or y0 + h > frame.shape[0] or x0 + w > frame.shape[1]:
        raise ValueError(
            f"patch {i} at (x0={x0}, y0={y0}) of {h}x{w} px does not fit in the "
            f"{frame.shape[0]}x{frame.shape[1]} frame"
        )


def crop_patches(frame: np.ndarray, origins: Sequence[tuple[int, int]], size: int) -> list[np.ndarray]:
    """Square ``size`` patches of ``frame`` with top-left corners ``origins`` = [(x0, y0), ...]."""
    out = []
    for i, origin in enumerate(origins):
        x0, y0 = int(origin[0]), int(origin[1])
        _check_window(frame, (x0, y0), (size, size), i)
        out.append(frame[y0 : y0 + size, x0 : x0 + size].copy())
    return out


def paste_patches(
    frame: np.ndarray, patches: Sequence[np.ndarray], origins: Sequence[tuple[int, int]]
) -> np.ndarray:
    """A copy of ``frame`` with each patch written at its (x0, y0); later patches win where they overlap."""
    if len(patches) != len(origins):
        raise ValueError(f"{len(patches)} patches but {len(origins)} origins")
    out = frame.copy()
    for i, (patch, origin) in enumerate(zip(patches, origins, strict=True)):
        x0, y0 = int(origin[0]), int(origin[1])
        _check_window(frame, (x0, y0), patch.shape[:2], i)
        if patch.shape[2:] != frame.shape[2:]:
            raise ValueError(f"patch {i} has shape {patch.shape}, the frame {frame.shape}: channels differ")
        out[y0 : y0 + patch.shape[0], x0 : x0 + patch.shape[1]] = patch
    return out


def by_method(
    partitions: Mapping[str, Any], name: str = "converted_patches", item: str = "patch_id"
) -> dict[str, dict[str, Any]]:
    """``{method: {item: partition}}`` from the catalog keys ``<method>/<item>`` of converted
    patches or frames (the partitions themselves, loaders or arrays, are passed through); a bad key
    is named with the dataset's ``name``."""
    out: dict[str, dict[str, Any]] = {}
    for key, part in partitions.items():
        method, sep, rest = str(key).replace("\\", "/").partition("/")
        if not sep or not rest:
            raise ValueError(f"{name}: key {key!r} is not '<method>/<{item}>'")
        out.setdefault(method, {})[rest] = part
    return out
