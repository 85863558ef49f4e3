"""``SfMMapDataset``: the day map folder (``night_pipeline.mapping.sfm_map``) in the catalog.

Saving moves the built folder beside its final place and swaps it in, so a killed run never
leaves a half-written map under the dataset's path; loading opens it lazily."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from kedro.io.core import AbstractDataset, DatasetError

from night_pipeline.atomic import saving_folder, swap_in
from night_pipeline.mapping.sfm_map import SfMMap

MARKER = "map.json"


class SfMMapDataset(AbstractDataset[SfMMap, SfMMap]):
    """A map folder: ``model/`` (COLMAP), ``features/``, ``frames.parquet``, ``retrieval.npy``,
    ``map.json``."""

    saves_atomically = True  # night_pipeline.datasets.atomic_saves: its folder is swapped in

    def __init__(self, path: str, metadata: dict[str, Any] | None = None) -> None:
        self._path = Path(path)
        self._filepath = self._path  # the incremental runner fingerprints every file below it
        self.metadata = metadata

    def _describe(self) -> dict[str, Any]:
        return {"path": str(self._path)}

    def load(self) -> SfMMap:
        if not (self._path / MARKER).is_file():
            raise DatasetError(f"no map under {self._path} (no {MARKER})")
        return SfMMap(self._path)

    def save(self, data: SfMMap) -> None:
        src = Path(data.path)
        if not (src / MARKER).is_file():
            raise DatasetError(f"{src} holds no finished map (no {MARKER})")
        if src.resolve() == self._path.resolve():
            return
        tmp = saving_folder(self._path)
        # a rename when the map was built under the data folder (the run's scratch folder, see
        # RunGuardHooks); else a copy, then a removal
        shutil.move(str(src), str(tmp))
        swap_in(tmp, self._path)

    def _exists(self) -> bool:
        return (self._path / MARKER).is_file()
