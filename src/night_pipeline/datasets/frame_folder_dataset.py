"""``FrameFolderDataset``: the image files of a dataset's raw folder, as a read-only
partitioned dataset.

Ingestion takes it as an input so that the frames are seen through the catalog: the
incremental runner fingerprints every partition (size and modification time, the content hash
when those changed), so a frame changed in place, added or deleted re-runs ingestion and what
depends on it. Partition ids are the frames' paths relative to the folder (``night_1/cam0/
000012.png``); loading one decodes it with :class:`OpenCVImageDataset`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from kedro.io.core import DatasetError
from kedro_datasets.partitions import PartitionedDataset

from night_pipeline.ingestion.sources import list_image_files


class FrameFolderDataset(PartitionedDataset):
    """Every image file below ``path`` (``.png .jpg .jpeg .bmp .tif .tiff``, hidden files and
    folders skipped, folder symlinks not followed), local file system only.

    Example catalog entry::

        raw_frames:
          type: night_pipeline.datasets.frame_folder_dataset.FrameFolderDataset
          path: ${globals:raw_root}
    """

    def __init__(self, path: str, metadata: dict[str, Any] | None = None) -> None:
        super().__init__(path=path, dataset="night_pipeline.datasets.image_dataset.OpenCVImageDataset",
                         metadata=metadata)
        if self._protocol not in (None, "", "file", "local"):
            raise DatasetError(f"FrameFolderDataset reads local folders only, got {path}")

    def _list_partitions(self) -> list[str]:
        if self._cached_partitions is None:
            root = Path(self._normalized_path)
            files = list_image_files(root) if root.is_dir() else []
            self._cached_partitions = [str(root / rel) for rel in files]
        return self._cached_partitions

    def _path_to_partition(self, path: str) -> str:
        return Path(path).relative_to(self._normalized_path).as_posix()

    def load(self) -> dict[str, Any]:
        """``{relative path: loader}``; an empty dict when the folder holds no frame (the
        listing then reports every metadata row's file as missing)."""
        try:
            return super().load()  # lists the folder once (it clears the cache first)
        except DatasetError:
            if self._cached_partitions:
                raise
            return {}

    def save(self, data: dict[str, Any]) -> None:
        raise DatasetError("raw frames are an input: FrameFolderDataset does not save")
