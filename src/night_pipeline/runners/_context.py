"""What the runners need to know about the running session (set by the project's hooks)."""

from __future__ import annotations

_STATE: dict[str, str | None] = {"data_root": None}


def set_data_root(path: str | None) -> None:
    _STATE["data_root"] = path


def data_root() -> str | None:
    return _STATE["data_root"]
