"""What the runners need to know about the running session (set by the project's hooks)."""

from __future__ import annotations

_STATE: dict[str, str | None] = {"data_root": None}


def set_data_root(path: str | None) -> None:
    _STATE["data_root"] = path


def data_root() -> str | None:
    return _STATE["data_root"]


_REMOTE: dict[str, dict] = {}


def record_remote(report: dict) -> None:
    """A node that ran elsewhere (a Dask worker): its timings, for the run-timings hook."""
    _REMOTE[report["node"]] = report


def pop_remote() -> dict[str, dict]:
    out = dict(_REMOTE)
    _REMOTE.clear()
    return out
