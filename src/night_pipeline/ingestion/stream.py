"""Decoding many frames on worker processes with bounded memory.

Workers receive paths and return :class:`~night_pipeline.ingestion.decode.FrameStats` or a
reason, never pixels; :func:`~night_pipeline.parallel.ordered_map` keeps results in input order
and pulls the path iterator lazily, so memory holds a few chunks of frames being decoded, whatever
the number of frames (on a process pool, or on the Dask cluster when a Dask worker runs the node).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path

from tqdm.auto import tqdm

from night_pipeline.ingestion.decode import FrameError, FrameStats, inspect_frame
from night_pipeline.parallel import ordered_map

Result = tuple[FrameStats | None, str | None, str]  # stats, reason, detail


def _inspect(path: str) -> Result:
    try:
        return inspect_frame(Path(path)), None, ""
    except FrameError as exc:
        return None, exc.reason, exc.detail


def inspect_frames(paths: Iterable[str | Path], *, workers: int = 1, chunksize: int = 8,
                   total: int | None = None, desc: str = "ingesting frames") -> Iterator[Result]:
    """Inspect every path in order, on ``workers`` processes (1: in this process).

    Yields ``(stats, None, "")`` for a good frame and ``(None, reason, detail)`` for a bad one.
    """
    bar = tqdm(total=total, desc=desc, unit="frame")
    try:
        yield from ordered_map(_inspect, (str(p) for p in paths), workers=int(workers),
                               chunksize=max(1, int(chunksize)), on_result=bar.update)
    finally:
        bar.close()
