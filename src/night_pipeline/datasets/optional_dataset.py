"""``OptionalDataset``: a catalog entry a user's data may lack (the synthetic truth, for example).

It wraps any dataset; ``load`` gives ``default`` (``None`` unless set) when the wrapped data does
not exist, so the node reading it decides what an absent input means (pairing reports its
metrics without the truth block) instead of the run failing before the node. The incremental
runner fingerprints an absent optional input as absent (a stable value), so its absence does
not make the node run every time, and its appearance does. When the node that makes it is left
out of a run (its stage lacks labels or poses), the runner calls :meth:`treat_as_absent`: a
file an earlier run left is not read as if it were current.
"""

from __future__ import annotations

from copy import deepcopy
from typing import Any

from kedro.io.core import AbstractDataset, parse_dataset_definition

FINGERPRINTED = ("_filepath", "_protocol", "_fs", "_get_load_path", "_list_partitions", "_path",
                 "_normalized_path", "_invalidate_caches", "_filesystem")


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
        self._absent = False
        self.metadata = metadata

    @property
    def wrapped(self) -> AbstractDataset:
        return self._dataset

    def __getattr__(self, name: str) -> Any:
        # the runner reads these of a file or partitioned dataset to fingerprint it
        if name in FINGERPRINTED:
            return getattr(self.__dict__["_dataset"], name)
        raise AttributeError(name)

    def _describe(self) -> dict[str, Any]:
        return {"dataset": self._dataset._describe(), "default": self._default}

    def treat_as_absent(self) -> None:
        """Load the default from now on, whatever exists (its producer was left out of the run)."""
        self._absent = True

    def load(self) -> Any:
        if self._absent or not self._dataset.exists():
            return deepcopy(self._default)
        return self._dataset.load()

    def save(self, data: Any) -> None:
        self._dataset.save(data)

    def _exists(self) -> bool:
        return True  # an absent optional input is a valid state, not a missing one
