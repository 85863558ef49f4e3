"""``OptionalDataset``: a catalog entry a user's data may lack (the synthetic truth, for example).

It wraps any dataset; ``load`` gives ``default`` (``None`` unless set) when the wrapped data does
not exist, so the node reading it decides what an absent input means (pairing reports its
metrics without the truth block) instead of the run failing before the node. The incremental
runner fingerprints an absent optional input as absent (a stable value), so its absence does
not make the node run every time, and its appearance does.
"""

from __future__ import annotations

from copy import deepcopy
from typing import Any

from kedro.io.core import AbstractDataset, parse_dataset_definition


class OptionalDataset(AbstractDataset):
    """Example catalog entry::

        nearest_day_truth:
          type: night_pipeline.datasets.optional_dataset.OptionalDataset
          dataset: {type: pandas.CSVDataset, filepath: ${globals:raw_root}/truth/nearest_day.csv}
    """

    optional = True

    def __init__(self, dataset: dict[str, Any] | str, default: Any = None,
                 metadata: dict[str, Any] | None = None) -> None:
        config = {"type": dataset} if isinstance(dataset, str) else deepcopy(dataset)
        cls, kwargs = parse_dataset_definition(config)
        self._dataset = cls(**kwargs)
        self._default = default
        self.metadata = metadata

    @property
    def wrapped(self) -> AbstractDataset:
        return self._dataset

    def __getattr__(self, name: str) -> Any:
        # the runner reads a file dataset's _filepath / _protocol / _get_load_path to fingerprint it
        if name in ("_filepath", "_protocol", "_fs", "_get_load_path"):
            return getattr(self.__dict__["_dataset"], name)
        raise AttributeError(name)

    def _describe(self) -> dict[str, Any]:
        return {"dataset": self._dataset._describe(), "default": self._default}

    def load(self) -> Any:
        return self._dataset.load() if self._dataset.exists() else deepcopy(self._default)

    def save(self, data: Any) -> None:
        self._dataset.save(data)

    def _exists(self) -> bool:
        return True  # an absent optional input is a valid state, not a missing one
