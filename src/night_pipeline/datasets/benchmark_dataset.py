"""``BenchmarkDataset``: one of the raw layout's inputs (``raw_traversals``, ``raw_metadata``,
``raw_cameras``) read from a benchmark's own layout (Aachen Day-Night v1.1, RobotCar Seasons v2;
:mod:`night_pipeline.formats.benchmark_layout`), so a profile points ``raw_root`` at the dataset
as its authors publish it and ingestion reads it unchanged. Load only.
"""

from __future__ import annotations

from typing import Any

from kedro.io.core import AbstractDataset, DatasetError

from night_pipeline.formats.benchmark_layout import raw_tables, read_benchmark

PARTS = ("traversals", "metadata", "cameras")


class BenchmarkDataset(AbstractDataset):
    """Example catalog entry (``conf/aachen_v1_1/catalog.yml``)::

    raw_metadata:
      type: night_pipeline.datasets.benchmark_dataset.BenchmarkDataset
      root: ${globals:raw_root}
      layout: aachen_v1_1
      part: metadata
      query_sets: [night]
    """

    def __init__(
        self,
        root: str,
        layout: str,
        part: str,
        query_sets: list[str] | None = None,
        metadata: dict[str, Any] | None = None,
    ) -> None:
        if part not in PARTS:
            raise DatasetError(f"BenchmarkDataset: part {part!r} is not one of {list(PARTS)}")
        self._root, self._layout, self._part = str(root), str(layout), part
        self._query_sets = None if query_sets is None else list(query_sets)
        self.metadata = metadata

    def _describe(self) -> dict[str, Any]:
        return {
            "root": self._root,
            "layout": self._layout,
            "part": self._part,
            "query_sets": self._query_sets,
        }

    def load(self) -> Any:
        traversals, metadata, cameras = raw_tables(read_benchmark(self._root, self._layout, self._query_sets))
        return {"traversals": traversals, "metadata": metadata, "cameras": cameras}[self._part]

    def save(self, data: Any) -> None:
        raise DatasetError(
            f"BenchmarkDataset ({self._layout} at {self._root}) is read-only: the dataset as published"
        )

    def _exists(self) -> bool:
        try:
            read_benchmark(self._root, self._layout, self._query_sets)
        except (OSError, ValueError):
            return False
        return True
