"""The interface every night-to-day method implements, and helpers they share.

A translator is built from its parameter dict (``Translator(params, device=..., seed=...)``), fitted on night
and day images (:meth:`Translator.fit`), converts batches of uint8 images (:meth:`Translator.convert`) and
saves
itself to a directory (:meth:`Translator.save`, read back by :meth:`Translator.load` or
:func:`night_pipeline.translation.registry.load_translator`). Images are numpy uint8 arrays, ``(H, W)`` for
grayscale or ``(H, W, C)``; a batch is an ``(N, H, W[, C])`` array or a sequence of such images.
"""

from __future__ import annotations

import hashlib
import json
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pandas as pd
import torch

from night_pipeline import checks
from night_pipeline.atomic import write_bytes
from night_pipeline.training import resolve_device

META_FILE = "translator.json"
Images = np.ndarray | Sequence[np.ndarray]


def as_image_list(images: Images, what: str = "images") -> list[np.ndarray]:
    """Validate a batch of uint8 images and return it as a list of ``(H, W)`` or ``(H, W, C)`` arrays."""
    if isinstance(images, np.ndarray):
        if images.ndim not in (3, 4):
            raise ValueError(f"{what}: expected an (N, H, W[, C]) array, got shape {images.shape}")
        items = list(images)
    else:
        items = list(images)
    for i, raw in enumerate(items):
        img = np.asarray(raw)
        if img.dtype != np.uint8:
            raise ValueError(f"{what}[{i}]: expected uint8 pixels, got {img.dtype}")
        if img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] not in (1, 3)):
            raise ValueError(f"{what}[{i}]: expected (H, W) or (H, W, 1|3), got shape {img.shape}")
        items[i] = img
    return items


def channels_of(img: np.ndarray) -> int:
    return 1 if img.ndim == 2 else img.shape[2]


def like_input(outputs: list[np.ndarray], images: Images) -> Images:
    """Return outputs as an array when the input was an array, else as a list."""
    if isinstance(images, np.ndarray):
        return np.stack(outputs) if outputs else images.copy()
    return outputs


def to_tensor(images: Sequence[np.ndarray], channels: int) -> torch.Tensor:
    """uint8 images of one size -> float tensor (N, C, H, W) in [-1, 1]."""
    arr = np.stack([img if img.ndim == 3 else img[:, :, None] for img in images]).astype(np.float32)
    if arr.shape[3] != channels:
        raise ValueError(f"expected {channels}-channel images, got {arr.shape[3]} channels")
    return torch.from_numpy(arr).permute(0, 3, 1, 2).contiguous().div_(127.5).sub_(1.0)


def from_tensor(t: torch.Tensor, gray_2d: bool) -> list[np.ndarray]:
    """(N, C, H, W) in [-1, 1] -> uint8 images (2-D when grayscale and ``gray_2d``)."""
    arr = ((t.detach().float().cpu().clamp(-1, 1) + 1.0) * 127.5).round().to(torch.uint8)
    arr = arr.permute(0, 2, 3, 1).numpy()
    return [a[:, :, 0] if (gray_2d and a.shape[2] == 1) else a for a in arr]


def fingerprint(*parts: Any) -> str:
    """sha256 of arrays and JSON-able values (params, data) to tie a checkpoint to what produced it."""
    h = hashlib.sha256()
    for part in parts:
        if isinstance(part, np.ndarray):
            h.update(str((part.shape, part.dtype.str)).encode())
            h.update(np.ascontiguousarray(part).tobytes())
        elif isinstance(part, (list, tuple)) and part and isinstance(part[0], np.ndarray):
            for a in part:
                h.update(str((a.shape, a.dtype.str)).encode())
                h.update(np.ascontiguousarray(a).tobytes())
        else:
            h.update(json.dumps(part, sort_keys=True, default=str).encode())
    return h.hexdigest()


def atomic_write_json(path: Path, obj: Any) -> None:
    write_bytes(path, json.dumps(obj, indent=2, sort_keys=True, default=str).encode())


FIT_DATA = ("patch_pairs", "frame_pairs", "unpaired_frames", "nothing")


class Translator(ABC):
    """A night-to-day method.

    Subclasses set ``name`` (the registry key), ``DEFAULTS`` (every parameter with its default),
    ``requires_pairs`` (True: ``fit`` needs pixel-aligned night/day pairs of equal count and size)
    and ``fits_on``: the data it is fitted on, in order of preference, from :data:`FIT_DATA`
    (``patch_pairs``: aligned night/day sign patches; ``frame_pairs``: whole night frames with the
    paired day frame warped onto them; ``unpaired_frames``: night and day frames; ``nothing``:
    no data needed). A method whose data a run lacks is left out of it; a method that never
    fits on patches converts whole frames, and the test patches are cut from its frames.
    """

    name: ClassVar[str] = ""
    DEFAULTS: ClassVar[dict[str, Any]] = {}
    requires_pairs: ClassVar[bool] = True
    trainable: ClassVar[bool] = False
    fits_on: ClassVar[tuple[str, ...]] = ("patch_pairs",)

    @classmethod
    def converts_frames(cls) -> bool:
        """True for a method that sees whole frames only (test patches are cut from its output)."""
        return "patch_pairs" not in cls.fits_on

    def __init__(
        self, params: Mapping[str, Any] | None = None, device: str | None = "auto", seed: int = 0
    ) -> None:
        self.params = checks.with_defaults(self.DEFAULTS, params, f"translation method {self.name!r}")
        self.device_name = device or "auto"
        self.device = resolve_device(device)
        self.seed = int(seed)
        self.fitted = False
        self.validate_params()

    # --- interface -------------------------------------------------------------------------------------
    def validate_params(self) -> None:  # noqa: B027 - optional hook
        """Check parameters (sizes, ranges) before any work; raise ``ValueError`` naming the value."""

    @abstractmethod
    def fit(
        self, night: Images, day: Images, checkpoint_dir: str | Path | None = None, progress: bool = False
    ) -> pd.DataFrame:
        """Fit on night and day images (paired when ``requires_pairs``); return the per-epoch loss table."""

    @abstractmethod
    def convert(self, images: Images, seed: int | None = None) -> Images:
        """Convert night uint8 images to day; same container type, sizes and channels as the input."""

    def save(self, path: str | Path) -> None:
        """Write the fitted method to the directory ``path`` (``translator.json`` plus method files)."""
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        self._save_state(path)
        atomic_write_json(
            path / META_FILE,
            {
                "method": self.name,
                "params": self.params,
                "seed": self.seed,
                "fitted": self.fitted,
                "state": self._meta_state(),
            },
        )

    @classmethod
    def load(cls, path: str | Path, device: str | None = "auto") -> Translator:
        """Read a translator written by :meth:`save`."""
        path = Path(path)
        meta_path = path / META_FILE
        if not meta_path.is_file():
            raise FileNotFoundError(f"{meta_path} not found: not a saved translator directory")
        meta = json.loads(meta_path.read_text())
        if meta.get("method") != cls.name:
            raise ValueError(f"{meta_path} holds method {meta.get('method')!r}, not {cls.name!r}")
        obj = cls(meta["params"], device=device, seed=meta.get("seed", 0))
        obj._load_state(path, meta.get("state", {}))
        obj.fitted = bool(meta.get("fitted", True))
        return obj

    # --- hooks for save/load ---------------------------------------------------------------------------
    def _meta_state(self) -> dict[str, Any]:
        return {}

    def _save_state(self, path: Path) -> None:  # noqa: B027 - optional hook
        pass

    def _load_state(self, path: Path, state: dict[str, Any]) -> None:  # noqa: B027 - optional hook
        pass

    # --- shared checks ---------------------------------------------------------------------------------
    def _check_fit_inputs(self, night: Images, day: Images) -> tuple[list[np.ndarray], list[np.ndarray]]:
        night_l, day_l = as_image_list(night, "night"), as_image_list(day, "day")
        if not night_l or not day_l:
            raise ValueError(
                f"{self.name}: fit needs night and day images, got {len(night_l)} and {len(day_l)}"
            )
        if self.requires_pairs:
            if len(night_l) != len(day_l):
                raise ValueError(
                    f"{self.name}: paired fit needs as many day as night images, "
                    f"got {len(night_l)} night and {len(day_l)} day"
                )
            for i, (a, b) in enumerate(zip(night_l, day_l, strict=True)):
                if a.shape != b.shape:
                    raise ValueError(
                        f"{self.name}: pair {i} has night shape {a.shape} but day shape {b.shape}"
                    )
        return night_l, day_l

    def _require_fitted(self) -> None:
        if not self.fitted:
            raise RuntimeError(f"{self.name}: convert called before fit (or load)")
