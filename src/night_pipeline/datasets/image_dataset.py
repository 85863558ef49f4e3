"""``OpenCVImageDataset``: one image file read and written with OpenCV, in the kedro-datasets
style. Unlike ``pillow.ImageDataset`` it keeps 16-bit depth and writes atomically (temporary
name, then rename: ``atomic_saves.filesystem``), so no mask or patch is ever half-written.
"""

from __future__ import annotations

from copy import deepcopy
from pathlib import PurePosixPath
from typing import Any

import cv2
import numpy as np
from kedro.io.core import AbstractDataset, DatasetError, get_filepath_str, get_protocol_and_path

from night_pipeline.datasets.atomic_saves import filesystem


class OpenCVImageDataset(AbstractDataset[np.ndarray, np.ndarray]):
    """Loads an image as a numpy array (``IMREAD_UNCHANGED``: gray stays 2-D, 16-bit stays
    16-bit; colour is BGR as OpenCV reads it) and saves an array in the format its extension names.

    Example catalog entry, as the dataset of a ``partitions.PartitionedDataset``::

        dynamic_masks:
          type: partitions.PartitionedDataset
          path: data/04_feature/dynamic_masks
          dataset: night_pipeline.datasets.image_dataset.OpenCVImageDataset
          filename_suffix: .png
    """

    def __init__(self, filepath: str, save_args: dict[str, Any] | None = None,
                 credentials: dict[str, Any] | None = None, fs_args: dict[str, Any] | None = None,
                 metadata: dict[str, Any] | None = None) -> None:
        protocol, path = get_protocol_and_path(filepath)
        self._protocol = protocol
        self._fs = filesystem(protocol, **(credentials or {}), **(fs_args or {}))
        self._filepath = PurePosixPath(path)
        self._save_args = deepcopy(save_args) or {}
        self.metadata = metadata

    def _describe(self) -> dict[str, Any]:
        return {"filepath": self._filepath, "protocol": self._protocol, "save_args": self._save_args}

    def load(self) -> np.ndarray:
        path = get_filepath_str(self._filepath, self._protocol)
        with self._fs.open(path, "rb") as fh:
            data = np.frombuffer(fh.read(), np.uint8)
        image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
        if image is None:
            raise DatasetError(f"{path} is not an image OpenCV can decode")
        return image

    def save(self, data: np.ndarray) -> None:
        path = get_filepath_str(self._filepath, self._protocol)
        ext = self._filepath.suffix or ".png"
        params = [int(v) for kv in self._save_args.get("params", {}).items() for v in kv]
        ok, buf = cv2.imencode(ext, np.asarray(data), params)
        if not ok:
            raise DatasetError(f"could not encode an array of shape {np.shape(data)} as {ext} for {path}")
        self._fs.makedirs(get_filepath_str(self._filepath.parent, self._protocol), exist_ok=True)
        with self._fs.open(path, "wb") as fh:
            fh.write(buf.tobytes())

    def _exists(self) -> bool:
        return self._fs.exists(get_filepath_str(self._filepath, self._protocol))
