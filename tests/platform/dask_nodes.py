"""Node functions for the Dask runner's test (pickled by value, so workers need not import them)."""

import os
import time


def make_part(seed: int) -> dict:
    time.sleep(0.4)  # long enough that one worker cannot take every task
    return {"value": seed * seed, "pid": os.getpid()}


def join(*parts: dict) -> dict:
    return {"total": sum(p["value"] for p in parts), "pids": sorted({p["pid"] for p in parts})}
