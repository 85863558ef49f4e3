"""Decoding many frames on worker processes with bounded memory.

Workers receive paths and return :class:`~night_pipeline.ingestion.decode.FrameStats` or a
reason, never pixels; :func:`~night_pipeline.parallel.ordered_map` keeps results in input order
and pulls the path iterator lazily, so memory holds a few chunks of frames being decoded, whatever
the number of frames (on a process pool, or on the Dask cluster when a Dask worker runs the node).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from functools import partial
from pathlib import Path

from night_pipeline.ingestion.config import IngestionConfig
from night_pipeline.ingestion.decode import (
    FrameError,
    FrameStats,
    inspect_frame,
)
from night_pipeline.parallel import ordered_map

Result = tuple[FrameStats | None, str | None, str]  # stats, reason, detail


def _inspect(path: str, max_pixels: int, min_side: int) -> Result:
    try:
        return inspect_frame(Path(path), max_pixels, min_side), None, ""
    except FrameError as exc:
        return None, exc.reason, exc.detail


def inspect_frames(
    paths: Iterable[str | Path], config: IngestionConfig, total: int | None = None
) -> Iterator[Result]:
    """Inspect every path in order, on ``config.workers`` processes (1: in this process), each frame
    checked against ``config``'s size limits; a progress bar over ``total`` frames.

    Yields ``(stats, None, "")`` for a good frame and ``(None, reason, detail)`` for a bad one.
    """
    work = partial(_inspect, max_pixels=int(config.max_pixels), min_side=int(config.min_side))
    yield from ordered_map(
        work,
        (str(p) for p in paths),
        workers=int(config.workers),
        chunksize=max(1, int(config.chunksize)),
        progress={"total": total, "desc": "ingesting frames", "unit": "frame"},
    )
