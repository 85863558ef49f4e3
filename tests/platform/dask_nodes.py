"""Node functions for the Dask runner's test (pickled by value, so workers need not import them)."""

import os
import time


def make_part(seed: int) -> dict:
    time.sleep(0.4)  # long enough that one worker cannot take every task
    return {"value": seed * seed, "pid": os.getpid()}


def join(*parts: dict) -> dict:
    return {"total": sum(p["value"] for p in parts), "pids": sorted({p["pid"] for p in parts})}


def square_with_pid(x: int) -> tuple[int, int]:
    time.sleep(0.05)  # long enough that one worker cannot take every chunk
    return x * x, os.getpid()


def ordered_map_in_a_task(n: int, chunksize: int) -> list[tuple[int, int]]:
    """What a node does: an ordered map over its items, run from inside a Dask task."""
    from night_pipeline.parallel import ordered_map

    return list(ordered_map(square_with_pid, range(n), chunksize=chunksize))


def opencv_threads(_: int) -> int:
    import cv2

    return cv2.getNumThreads()
