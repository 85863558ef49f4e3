"""Decoding many frames on worker processes with bounded memory.

Workers receive paths and return :class:`~night_pipeline.ingestion.decode.FrameStats` or a
reason, never pixels; ``Pool.imap`` keeps results in input order and pulls the path iterator
lazily, so memory holds at most ``workers * chunksize`` frames being decoded, whatever the
number of frames.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Iterable, Iterator
from pathlib import Path

from tqdm.auto import tqdm

from night_pipeline.ingestion.decode import FrameError, FrameStats, inspect_frame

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
    items = (str(p) for p in paths)
    bar = tqdm(total=total, desc=desc, unit="frame")
    try:
        if workers <= 1:
            for path in items:
                yield _inspect(path)
                bar.update()
            return
        ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
        with ctx.Pool(int(workers)) as pool:
            for result in pool.imap(_inspect, items, chunksize=max(1, int(chunksize))):
                yield result
                bar.update()
    finally:
        bar.close()
