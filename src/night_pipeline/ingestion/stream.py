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

from tqdm.auto import tqdm

from night_pipeline.ingestion.decode import (
    DEFAULT_MAX_PIXELS,
    DEFAULT_MIN_SIDE,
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


def inspect_frames(paths: Iterable[str | Path], *, workers: int = 1, chunksize: int = 8,
                   total: int | None = None, desc: str = "ingesting frames",
                   max_pixels: int = DEFAULT_MAX_PIXELS,
                   min_side: int = DEFAULT_MIN_SIDE) -> Iterator[Result]:
    """Inspect every path in order, on ``workers`` processes (1: in this process).

    Yields ``(stats, None, "")`` for a good frame and ``(None, reason, detail)`` for a bad one.
    """
    bar = tqdm(total=total, desc=desc, unit="frame")
    try:
        work = partial(_inspect, max_pixels=int(max_pixels), min_side=int(min_side))
        yield from ordered_map(work, (str(p) for p in paths), workers=int(workers),
                               chunksize=max(1, int(chunksize)), on_result=bar.update)
    finally:
        bar.close()
