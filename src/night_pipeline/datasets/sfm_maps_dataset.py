"""``SfMMapsDataset``: the maps of the day traversal, one per feature configuration
(``night_pipeline.mapping.sfm_map.SfMMaps``), in the catalog.

It saves as :class:`SfMMapDataset` does — the finished folder swapped in whole, so a killed build
leaves no half-written maps — and its mark of a finished folder is the maps' index (``map.json``,
written after every map); loading opens the maps lazily."""

from __future__ import annotations

from kedro.io.core import DatasetError

from night_pipeline.datasets.sfm_map_dataset import SfMMapDataset
from night_pipeline.mapping.sfm_map import MAPS_INDEX, SfMMaps


class SfMMapsDataset(SfMMapDataset):
    """A folder of map folders named by feature configuration, and their index ``map.json``."""

    def load(self) -> SfMMaps:  # type: ignore[override]
        if not (self._path / MAPS_INDEX).is_file():
            raise DatasetError(f"no maps under {self._path} (no {MAPS_INDEX})")
        return SfMMaps(self._path)
