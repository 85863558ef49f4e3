"""``TorchModelDataset``: a model artefact (weights + how to rebuild the model) in the kedro-datasets style.

Saves ``{"format", "config", "state_dict", "metadata"}`` with ``torch.save`` and loads it back with
``torch.load(weights_only=True)`` into a ready model in eval mode, rebuilt by the builder that the
config names (a dotted path to a function taking the config's ``kwargs``). The model to save carries
its config as ``model.night_pipeline_config`` (set by the project's builders).
"""

from __future__ import annotations

import importlib
import io
from copy import deepcopy
from pathlib import PurePosixPath
from typing import TYPE_CHECKING, Any

from kedro.io.core import AbstractDataset, DatasetError, get_filepath_str, get_protocol_and_path

from night_pipeline.datasets.atomic_saves import filesystem

if TYPE_CHECKING:  # torch is imported where a model is read or written: a catalog that merely
    from torch import nn  # holds this dataset (every `kedro run`, a no-op one too) costs no torch import

FORMAT = "night_pipeline.torch_model/1"


def _builder(dotted: str):
    module, _, name = dotted.rpartition(".")
    if not module:
        raise DatasetError(f"TorchModelDataset: builder {dotted!r} is not a dotted path")
    return getattr(importlib.import_module(module), name)


class TorchModelDataset(AbstractDataset["nn.Module", "nn.Module"]):
    """Loads and saves a torch ``nn.Module`` built by a project builder.

    Example catalog entry::

        segmentation_model:
          type: night_pipeline.datasets.torch_model_dataset.TorchModelDataset
          filepath: ${globals:data_root}/06_models/segmentation/model.pt
          load_args: {map_location: cpu}
    """

    DEFAULT_LOAD_ARGS: dict[str, Any] = {"map_location": "cpu"}

    def __init__(
        self,
        *,
        filepath: str,
        load_args: dict | None = None,
        credentials: dict | None = None,
        fs_args: dict | None = None,
        metadata: dict | None = None,
    ):
        protocol, path = get_protocol_and_path(filepath)
        self._protocol = protocol
        self._fs = filesystem(protocol, **(credentials or {}), **(fs_args or {}))
        self._filepath = PurePosixPath(path)
        self._load_args = {**self.DEFAULT_LOAD_ARGS, **(load_args or {})}
        self.metadata = metadata

    def _describe(self) -> dict[str, Any]:
        return {"filepath": self._filepath, "protocol": self._protocol, "load_args": self._load_args}

    def load(self) -> nn.Module:
        from night_pipeline.checkpoints import read_checkpoint  # names the file when it is no checkpoint

        path = get_filepath_str(self._filepath, self._protocol)
        with self._fs.open(path, "rb") as f:
            payload = read_checkpoint(path, "TorchModelDataset", data=f.read(), **self._load_args)
        if not isinstance(payload, dict) or payload.get("format") != FORMAT:
            raise DatasetError(f"TorchModelDataset: {path} is not a {FORMAT} artefact")
        config = payload["config"]
        model = _builder(config["builder"])(**config["kwargs"])
        model.load_state_dict(payload["state_dict"])
        model.night_pipeline_config = config
        model.night_pipeline_metadata = payload.get("metadata", {})
        return model.eval()

    def save(self, data: nn.Module) -> None:
        import torch

        config = getattr(data, "night_pipeline_config", None)
        if not config or "builder" not in config:
            raise DatasetError(
                "TorchModelDataset: the model has no 'night_pipeline_config' (build it with a "
                "project builder such as night_pipeline.segmentation.model.build_maskrcnn)"
            )
        state = {k: v.detach().cpu() for k, v in data.state_dict().items()}
        payload = {
            "format": FORMAT,
            "config": deepcopy(config),
            "state_dict": state,
            "metadata": deepcopy(getattr(data, "night_pipeline_metadata", {})),
        }
        buffer = io.BytesIO()
        torch.save(payload, buffer)
        path = get_filepath_str(self._filepath, self._protocol)
        self._fs.makedirs(str(PurePosixPath(path).parent), exist_ok=True)
        with self._fs.open(path, "wb") as f:  # a temporary name, then a rename, on a local disk
            f.write(buffer.getvalue())

    def _exists(self) -> bool:
        return self._fs.exists(get_filepath_str(self._filepath, self._protocol))
