"""One reader of torch checkpoint files. Every ``torch.load`` of a file a user names (a
segmentation model's ``pretrained_weights``, the pose regressor's ``checkpoints``), a catalog
dataset or a run wrote (the translators' weights, the training loops' resume checkpoints) goes
through :func:`read_checkpoint`, so a file that is not a checkpoint fails with an error naming the
file, the parameter that named it and what the file looks like, never with torch's bare
"Weights only load failed ... Unsupported operand". Imports torch only when a file is read.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

_ZIP = b"PK\x03\x04"  # torch.save's format since torch 1.6
_PICKLE = b"\x80"  # torch's legacy format opens with a pickle protocol byte


class CheckpointError(ValueError):
    """A checkpoint file that cannot be read or does not fit: ``path``, ``parameter`` (what
    named it) and ``problem`` (what is wrong with it)."""

    def __init__(self, path: str | Path, parameter: str, problem: str):
        self.path, self.parameter, self.problem = str(path), parameter, problem
        super().__init__(f"{parameter}: checkpoint {self.path!r} {problem}")

    def for_parameter(self, parameter: str) -> CheckpointError:
        """The same error under the parameter's full name (a caller that knows it)."""
        return type(self)(self.path, parameter, self.problem)


class MissingCheckpoint(CheckpointError, FileNotFoundError):
    """The checkpoint a parameter names is not a file."""


def describe_bytes(head: bytes, size: int) -> str:
    """What a file of ``size`` bytes starting with ``head`` looks like, for an error message."""
    if size == 0:
        return "an empty file"
    if head.startswith(_ZIP):
        return f"a zip archive of {size:,} bytes (torch's format)"
    if head.startswith(_PICKLE):
        return f"a pickle of {size:,} bytes"
    try:
        text = head[:60].decode("utf-8")
    except UnicodeDecodeError:
        return f"a binary file of {size:,} bytes, neither a zip archive nor a pickle"
    if text.isprintable() or all(c.isprintable() or c in "\r\n\t" for c in text):
        first = text.splitlines()[0] if text.strip() else text
        return f"a text file of {size:,} bytes starting {first[:40]!r}"
    return f"a file of {size:,} bytes, neither a zip archive nor a pickle"


def _torch_reason(exc: BaseException) -> str:
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    reason = lines[0] if lines else type(exc).__name__
    # weights_only's own advice (set weights_only=False) is not for user files: keep its verdict
    for line in lines:
        if line.startswith(("WeightsUnpickler error", "Unsupported")):
            reason = line
            break
    reason = reason.split(". ")[0].rstrip(".")  # the verdict, not torch's advice after it
    return f"{type(exc).__name__}: {reason[:200]}"


def read_checkpoint(
    path: str | Path,
    parameter: str,
    *,
    data: bytes | None = None,
    map_location: Any = "cpu",
    weights_only: bool = True,
    **load_args: Any,
) -> Any:
    """``torch.load`` of the file at ``path`` (or of its bytes ``data``, already read), or a
    :class:`CheckpointError` naming the file, ``parameter`` and what the file looks like.

    ``weights_only=True`` (the default) for every file a user names: tensors and plain
    containers only, no code run. A missing file is a :class:`MissingCheckpoint` (also a
    ``FileNotFoundError``).
    """
    import torch

    path = Path(path)
    if data is None and not path.is_file():
        what = "is a folder, not a file" if path.is_dir() else "does not exist"
        raise MissingCheckpoint(path, parameter, what)
    source = io.BytesIO(data) if data is not None else path
    try:
        return torch.load(source, map_location=map_location, weights_only=weights_only, **load_args)
    except Exception as exc:  # noqa: BLE001  (torch raises UnpicklingError, RuntimeError, EOFError...)
        try:
            head, size = (data[:64], len(data)) if data is not None else (_head(path), path.stat().st_size)
        except OSError as err:
            raise CheckpointError(path, parameter, f"cannot be read ({type(err).__name__}: {err})") from exc
        hint = ""
        if weights_only and head.startswith((_ZIP, _PICKLE)) and "Unsupported global" in str(exc):
            hint = " holding a pickled object, not only tensors (save its state_dict() instead)"
        elif head.startswith(_ZIP):
            hint = (
                ", damaged or not torch's" if _zip_complete(path, data) else ", cut short (no end of archive)"
            )
        raise CheckpointError(
            path,
            parameter,
            f"is not a torch checkpoint: {describe_bytes(head, size)}{hint}; torch said {_torch_reason(exc)}",
        ) from exc


def _zip_complete(path: Path, data: bytes | None) -> bool:
    """Whether a zip file keeps its end-of-central-directory record (in its last 64 KiB + 22 bytes)."""
    tail = 65_557
    if data is None:
        with open(path, "rb") as f:
            f.seek(max(0, path.stat().st_size - tail))
            data = f.read()
    return b"PK\x05\x06" in data[-tail:]


def _head(path: Path) -> bytes:
    with open(path, "rb") as f:
        return f.read(64)


def load_state(module: Any, state: Any, path: str | Path, parameter: str, strict: bool = True) -> Any:
    """``module.load_state_dict(state)``, or a :class:`CheckpointError` naming the file and
    ``parameter`` when the tensors do not fit the module."""
    if not isinstance(state, dict):
        raise CheckpointError(path, parameter, f"holds a {type(state).__name__}, not a state_dict")
    try:
        return module.load_state_dict(state, strict=strict)
    except (RuntimeError, KeyError, TypeError) as exc:
        raise CheckpointError(
            path, parameter, f"does not fit the {type(module).__name__}: {' '.join(str(exc).split())[:300]}"
        ) from exc
