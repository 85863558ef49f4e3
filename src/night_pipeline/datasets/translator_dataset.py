"""``TranslatorsDataset``: the fitted night-to-day methods, one sub-folder per method, each
written by ``Translator.save`` and read back whatever its method (``load_translator``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from kedro.io.core import AbstractDataset, DatasetError

from night_pipeline.atomic import saving_folder, swap_in

if TYPE_CHECKING:  # the translators import torch: only when one is loaded (a no-op run reads none)
    from night_pipeline.translation.base import Translator


class TranslatorsDataset(AbstractDataset[dict[str, "Translator"], dict[str, "Translator"]]):
    """A folder of saved translators: ``<path>/<method>/translator.json`` plus method files."""

    saves_atomically = True  # night_pipeline.datasets.atomic_saves: each method's folder is swapped in

    def __init__(self, path: str, device: str = "auto", metadata: dict[str, Any] | None = None) -> None:
        self._path = Path(path)
        self._filepath = self._path  # the incremental runner fingerprints every file below it
        self._device = device
        self.metadata = metadata

    def _describe(self) -> dict[str, Any]:
        return {"path": str(self._path), "device": self._device}

    def load(self) -> dict[str, Translator]:
        from night_pipeline.translation.base import META_FILE
        from night_pipeline.translation.registry import load_translator

        found = sorted(p.parent for p in self._path.glob(f"*/{META_FILE}"))
        if not found:
            raise DatasetError(f"no saved translator under {self._path}")
        return {p.name: load_translator(p, device=self._device) for p in found}

    def save(self, data: dict[str, Translator]) -> None:
        self._path.mkdir(parents=True, exist_ok=True)
        for name, translator in data.items():
            # write beside, then swap in: a crash never leaves a half-saved method under its name
            tmp = saving_folder(self._path / name)
            translator.save(tmp)
            swap_in(tmp, self._path / name)

    def _exists(self) -> bool:
        from night_pipeline.translation.base import META_FILE

        return any(self._path.glob(f"*/{META_FILE}"))
