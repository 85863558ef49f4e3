"""Node functions for the Dask runner's test (pickled by value, so workers need not import them).

Where a test asserts that two workers shared the work, it sets ``RENDEZVOUS`` to an empty folder:
each call then waits there until a second process has arrived, so one worker cannot take every
task however the machine schedules them (a sleep only made that unlikely).
"""

import os
import time
from pathlib import Path

RENDEZVOUS = "NIGHT_PIPELINE_TEST_RENDEZVOUS"


def meet_another_process(timeout_s: float = 120.0) -> None:
    """Block until two distinct processes have called this with the same ``RENDEZVOUS`` folder."""
    folder = os.environ.get(RENDEZVOUS)
    if not folder:
        return
    Path(folder, str(os.getpid())).touch()
    deadline = time.monotonic() + timeout_s
    while len(os.listdir(folder)) < 2:
        if time.monotonic() > deadline:
            raise TimeoutError("no second process took a task: the work was not shared")
        time.sleep(0.005)


def make_part(seed: int) -> dict:
    meet_another_process()
    return {"value": seed * seed, "pid": os.getpid()}


def join(*parts: dict) -> dict:
    return {"total": sum(p["value"] for p in parts), "pids": sorted({p["pid"] for p in parts})}


def square_with_pid(x: int) -> tuple[int, int]:
    meet_another_process()
    return x * x, os.getpid()


def ordered_map_in_a_task(n: int, chunksize: int) -> list[tuple[int, int]]:
    """What a node does: an ordered map over its items, run from inside a Dask task."""
    from night_pipeline.parallel import ordered_map

    return list(ordered_map(square_with_pid, range(n), chunksize=chunksize))


def opencv_threads(_: int) -> int:
    import cv2

    return cv2.getNumThreads()
