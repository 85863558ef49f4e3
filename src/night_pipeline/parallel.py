"""An ordered map over per-frame work, split into chunks for whatever workers are at hand.

- Inside a task on a ``dask.distributed`` worker (a node run by
  :class:`~night_pipeline.runners.DaskRunner`): the chunks are submitted to the same cluster, so
  every worker shares one node's per-frame work. ``worker_client`` secedes the node's task while
  it waits, so its own worker runs chunks too.
- Otherwise, with ``workers > 1``: a pool of that many processes, each with one OpenCV thread,
  since the processes are the parallelism: ``workers`` threaded processes on as many cores would
  oversubscribe them.
- Otherwise: in this process.

Results come back in input order whatever ran them, and at most ``window`` chunks are in flight,
so memory stays bounded by the chunk size and not by the number of frames. ``fn`` must be
picklable (a module-level function or a ``functools.partial`` of one).
"""

from __future__ import annotations

import multiprocessing as mp
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from itertools import islice
from typing import Any, TypeVar

# the tag of a node that keeps every core busy itself (a process pool of ordered_map, torch's
# threads): the incremental runner's pool runs it alone rather than beside other nodes
MULTICORE = "multicore"

T = TypeVar("T")
R = TypeVar("R")


def _apply(fn: Callable[[T], R], chunk: list[T]) -> list[R]:
    return [fn(item) for item in chunk]


def _chunks(items: Iterable[T], size: int) -> Iterator[list[T]]:
    it = iter(items)
    while chunk := list(islice(it, size)):
        yield chunk


def in_dask_task() -> bool:
    """Whether this code runs inside a task of a ``dask.distributed`` worker."""
    try:
        from distributed import get_worker
    except ImportError:
        return False
    try:
        get_worker()
    except ValueError:
        return False
    return True


def pool_context() -> Any:
    """Fork where the platform has it (workers inherit the loaded modules), else the default."""
    return mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()


def ordered_map(fn: Callable[[T], R], items: Iterable[T], *, workers: int = 1, chunksize: int = 8,
                progress: dict | None = None) -> Iterator[R]:
    """``fn(item)`` for every item, in input order, computed in chunks of ``chunksize`` items; at
    most twice as many chunks as workers are in flight (items are read no further ahead).

    Args:
        fn: the per-item work (picklable).
        items: consumed lazily.
        workers: processes outside Dask (1: this process). Inside a Dask task the cluster's
            workers are used instead.
        chunksize: items per task.
        progress: the progress bar's ``tqdm`` arguments (``desc``, ``total``, ``unit``, ``disable``);
            ``None``: no bar. It advances once per item yielded and closes with the iteration.
    """
    if chunksize < 1:
        raise ValueError(f"chunksize must be >= 1, got {chunksize}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if progress is None:
        yield from _ordered_map(fn, items, workers, chunksize, lambda: None)
        return
    from tqdm.auto import tqdm

    with tqdm(**progress) as bar:
        yield from _ordered_map(fn, items, workers, chunksize, bar.update)


def _ordered_map(
    fn: Callable[[T], R], items: Iterable[T], workers: int, chunksize: int, tick: Callable[[], Any]
) -> Iterator[R]:
    if in_dask_task():
        from distributed import worker_client

        with worker_client() as client:
            limit = 2 * max(1, len(client.scheduler_info().get("workers", {})))
            yield from _windowed(lambda chunk: _dask_result(client.submit(_apply, fn, chunk, pure=False)),
                                 items, chunksize, limit, tick)
        return
    if workers <= 1:
        for item in items:
            yield fn(item)
            tick()
        return
    import cv2

    threads = cv2.getNumThreads()
    # set before forking: the children inherit it (setting it inside a forked child whose parent's
    # OpenCV threads have run can hang); this process only collects results meanwhile
    cv2.setNumThreads(1)
    try:
        with pool_context().Pool(int(workers)) as pool:
            yield from _windowed(lambda chunk: pool.apply_async(_apply, (fn, chunk)).get, items, chunksize,
                                 2 * int(workers), tick)
            # every result is in: let the workers exit by themselves (the with block's terminate
            # sends SIGTERM, on which pycolmap's glog handler prints a stack trace in each worker)
            pool.close()
            pool.join()
    finally:
        cv2.setNumThreads(threads)


def _dask_result(future: Any) -> Callable[[], list]:
    def result() -> list:
        out = future.result()
        future.release()
        return out

    return result


def _windowed(submit: Callable[[list], Callable[[], list]], items: Iterable, chunksize: int, limit: int,
              tick: Callable[[], None]) -> Iterator[Any]:
    """Send chunks with ``submit`` (which returns a getter of the chunk's results), keeping at most
    ``limit`` in flight; yield the results in input order. Items are read only as chunks are sent."""
    pending: deque = deque()
    for chunk in _chunks(items, chunksize):
        pending.append(submit(chunk))
        if len(pending) >= limit:
            yield from _tick_each(pending.popleft()(), tick)
    while pending:
        yield from _tick_each(pending.popleft()(), tick)


def _tick_each(results: list, tick: Callable[[], None]) -> Iterator[Any]:
    for result in results:
        yield result
        tick()
