"""The localization nodes' settings as the domain functions read them: datasets, training
configuration, bootstrap and thresholds, torch threads (no Kedro). Shared by the ``localization``
and ``night_localization`` pipelines, and usable from a notebook or a study script."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

from night_pipeline.localization.errors import BENCHMARK_THRESHOLDS

if TYPE_CHECKING:
    from torch import nn

    from night_pipeline.evaluation.statistics import Resampling
    from night_pipeline.localization.data import FrameInputs
    from night_pipeline.localization.train import TrainConfig


def channel_stats(channel_statistics: dict) -> tuple[list[float], list[float]]:
    if "mean" not in channel_statistics or "std" not in channel_statistics:
        raise ValueError("channel_statistics must hold 'mean' and 'std' lists (masking pipeline output)")
    return list(channel_statistics["mean"]), list(channel_statistics["std"])


def frame_inputs(params: dict, channel_statistics: dict, masked: bool = False) -> FrameInputs:
    """How the study's frames become network inputs: ``params['input']``'s size, the run's channel
    statistics, masked (MT) or not."""
    from night_pipeline.localization.data import FrameInputs

    mean, std = channel_stats(channel_statistics)
    inp = params["input"]
    return FrameInputs(mean, std, int(inp["resize_height"]), int(inp["crop"]), masked=masked)


def train_config(params: dict) -> TrainConfig:
    from night_pipeline.localization.train import TrainConfig

    t = dict(params["train"])
    if "betas" in t:
        t["betas"] = tuple(float(b) for b in t["betas"])
    t.setdefault("seed", int(params.get("seed", 0)))
    return TrainConfig(**t)


def thresholds(params: dict) -> list[tuple[float, float]]:
    return [tuple(map(float, t)) for t in params.get("thresholds", BENCHMARK_THRESHOLDS)]


def bootstrap_settings(params: dict) -> Resampling:
    from night_pipeline.evaluation.statistics import Resampling

    b = params.get("bootstrap", {})
    n_boot, level = int(b.get("n_boot", 1000)), float(b.get("confidence", 0.95))
    return Resampling(n_boot, level, int(params.get("seed", 0)))


def load_models(partitions: Mapping[str, Callable | nn.Module]) -> dict[str, nn.Module]:
    from torch import nn

    return {
        k: (v() if callable(v) and not isinstance(v, nn.Module) else v) for k, v in sorted(partitions.items())
    }


def torch_threads(params: dict):
    """``localization.regressor.num_threads``: torch CPU threads inside a node (null: torch's
    default), restored afterwards. One thread is much faster than two on a CPU other processes
    keep busy."""
    from night_pipeline.training import torch_threads as threads

    return threads(params.get("num_threads"))


def regressor_params(regressor: dict, image_root: str | None, **blocks) -> dict:
    """The one dict the helpers read: ``localization.regressor`` with the frames' root and the
    other blocks a node takes (``saliency``, ``night``, ...). The nodes take the narrow
    ``params:localization.<block>`` inputs, so a change to one block re-runs only its readers."""
    return {**regressor, "image_root": image_root, **blocks}


def lazy(model: nn.Module) -> Callable[[], nn.Module]:
    """A saver for ``PartitionedDataset`` (it calls callables, and a module is callable)."""
    return lambda: model
