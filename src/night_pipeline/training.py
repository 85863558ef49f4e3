"""One scaffold for the project's resumable training loops (Mask R-CNN, the pose regressor,
pix2pix, ToDayGAN): the device, torch's thread count, the RNG state a checkpoint carries, the
atomic checkpoint write, and the seeded batches of an epoch. Imports torch: only the training
modules import it."""

from __future__ import annotations

import contextlib
import io
import logging
import os
import random
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from night_pipeline.atomic import write_bytes
from night_pipeline.checkpoints import CheckpointError, read_checkpoint

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunOptions:
    """How a training run is carried out, not what it learns (so none of it is in a fingerprint).

    ``checkpoint_dir``: a checkpoint after every epoch, and with ``resume`` a run continues from a
    checkpoint of the same fingerprint. ``stop_after_epochs`` ends the call early, as a killed run
    would (tests), leaving the checkpoint.
    """

    checkpoint_dir: str | os.PathLike | None = None
    resume: bool = True
    device: str | torch.device | None = None
    progress: bool = True
    stop_after_epochs: int | None = None

    def checkpoint_path(self, name: str) -> Path | None:
        return Path(self.checkpoint_dir) / name if self.checkpoint_dir is not None else None


def load_checkpoint(
    path: Path | None, fingerprint: str, map_location: Any = "cpu", parameter: str = "checkpoint_dir"
) -> dict | None:
    """The state saved at ``path`` when it was written under ``fingerprint`` (the run's parameters
    and data); ``None`` when there is none, or (with a warning) when it belongs to another run.

    A file there that is not a checkpoint of this project is a ``CheckpointError`` naming it and
    ``parameter`` (the folder's parameter). It is read with ``weights_only=False`` (it holds the
    generators' states): only a run of the project writes it, under a fingerprint.
    """
    if path is None or not path.is_file():
        return None
    remedy = "; delete it, or set resume: false, to start afresh"
    try:
        state = read_checkpoint(path, parameter, map_location=map_location, weights_only=False)
    except CheckpointError as err:
        raise CheckpointError(path, parameter, err.problem + remedy) from err.__cause__
    if not isinstance(state, dict):
        raise CheckpointError(
            path, parameter, f"holds a {type(state).__name__}, not a training checkpoint{remedy}"
        )
    if state.get("fingerprint") != fingerprint:
        logger.warning("Checkpoint %s was written for other parameters or data; starting afresh", path)
        return None
    return state


def resolve_device(name: str | torch.device | None = "auto") -> torch.device:
    """``'auto'`` (or None): ``cuda`` when available, else CPU; any other name is torch's."""
    if name in (None, "auto"):
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


@contextlib.contextmanager
def torch_threads(n: int | None) -> Iterator[None]:
    """Torch's intra-op thread count set to ``n`` inside the block (None or 0: left as it is)."""
    if not n:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(before)


def rng_state() -> dict[str, Any]:
    """Every global generator a loop may draw from: torch's, each CUDA device's, numpy's, Python's."""
    return {
        "torch": torch.get_rng_state(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else [],
        "numpy": np.random.get_state(),  # noqa: NPY002  (the global generator is what is saved)
        "python": random.getstate(),
    }


def set_rng_state(state: dict[str, Any]) -> None:
    """Restore what :func:`rng_state` saved (a checkpoint of an older format may lack some keys)."""
    torch.set_rng_state(state["torch"])
    cuda = state.get("cuda")
    if cuda is not None and len(cuda) and torch.cuda.is_available():
        if isinstance(cuda, torch.Tensor):  # one device's state (the translators' older checkpoints)
            torch.cuda.set_rng_state(cuda)
        else:
            torch.cuda.set_rng_state_all(cuda)
    if "numpy" in state:
        np.random.set_state(state["numpy"])  # noqa: NPY002
    if "python" in state:
        random.setstate(state["python"])


def save_atomic(obj: Any, path: str | os.PathLike) -> None:
    """``torch.save`` through :func:`~night_pipeline.atomic.write_bytes`: a checkpoint is whole or
    absent. Serialised in memory first, since ``torch.save`` to a path names the archive's folder
    after the file, and the temporary name's random part would make equal states differ by bytes."""
    buffer = io.BytesIO()
    torch.save(obj, buffer)
    write_bytes(path, buffer.getvalue())


def epoch_batches(n: int, steps: int, batch_size: int, seed: int, epoch: int) -> list[list[int]]:
    """``steps`` full batches of one epoch from seeded permutations of ``n`` items (repeated as
    needed): the same seed and epoch give the same batches, so a resumed run sees what an
    uninterrupted one would."""
    gen = torch.Generator().manual_seed(seed * 1000003 + epoch)
    order: list[int] = []
    while len(order) < steps * batch_size:
        order.extend(torch.randperm(n, generator=gen).tolist())
    return [order[i * batch_size : (i + 1) * batch_size] for i in range(steps)]
