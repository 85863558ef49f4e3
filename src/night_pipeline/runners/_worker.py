"""One node run in a worker process (a Dask worker or the incremental runner's process pool),
timed there: the session's hooks run in the main process and never see the node."""

from __future__ import annotations

import logging
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from kedro.pipeline.node import Node


def _not_a_left_out_stage(record: logging.LogRecord) -> bool:
    from night_pipeline.stages import StageSkipped

    return not isinstance(sys.exc_info()[1], StageSkipped)


@contextmanager
def left_out_stages_unlogged() -> Iterator[None]:
    """Kedro's node logs every exception it raises as ``ERROR Node ... failed``; a stage the data
    cannot feed (:class:`~night_pipeline.stages.StageSkipped`) is a decision, which the runner
    logs once, at INFO. In every process that runs nodes: the main one and each worker."""
    node_logger = logging.getLogger("kedro.pipeline.node")
    node_logger.addFilter(_not_a_left_out_stage)
    try:
        yield
    finally:
        node_logger.removeFilter(_not_a_left_out_stage)


def run_node_timed(node: Node, catalog: Any, is_async: bool, run_id: str | None) -> dict:
    """Run ``node`` here; report where and how long, for the run-timings hook
    (:meth:`~night_pipeline.hooks.RunTimingsHooks.record_remote_node`)."""
    from kedro.framework.hooks.manager import _create_hook_manager
    from kedro.runner.task import Task

    from night_pipeline.hooks import _cpu_seconds, _Sampler
    from night_pipeline.incremental import reads

    sampler = _Sampler()
    sampler.start()
    sampler.start_node(node.name)
    started = datetime.now(UTC).isoformat(timespec="seconds")
    t0, c0 = time.perf_counter(), _cpu_seconds()
    try:
        with left_out_stages_unlogged(), reads.collecting() as read:
            Task(node=node, catalog=catalog, hook_manager=_create_hook_manager(), is_async=is_async,
                 run_id=run_id).execute()
    finally:
        sampler.stopped.set()
    wall, cpu = time.perf_counter() - t0, _cpu_seconds() - c0
    peak = sampler.stop_node(node.name)
    return {"node": node.name, "worker": f"pid {os.getpid()}", "pid": os.getpid(), "wall_s": wall,
            "cpu_s": cpu, "peak_rss_mb": peak / 2**20, "started": started, "reads": sorted(read)}


def hand_to_hooks(hook_manager: Any, report: dict, method: str = "record_remote_node") -> None:
    """A node's timings from its worker (``method`` ``record_remote_start`` /
    ``record_remote_left_out``: the news that it started there / was left out there), to the
    session's hooks that take them (the run-timings hook): the hooks run in this process, the node
    did not."""
    plugins = hook_manager.get_plugins() if hook_manager is not None else None
    for plugin in plugins or ():  # Kedro's null manager (no session) returns None
        take = getattr(plugin, method, None)
        if callable(take):
            take(report)


def configure_worker(package: str | None, logging_config: dict | None) -> None:
    """A spawned worker knows nothing of the project: its settings and logging, as Kedro's own
    ``ParallelRunner`` sets them up in its processes."""
    from kedro.framework.project import configure_logging, configure_project

    _die_with_parent()
    if package:
        configure_project(package)
    if logging_config:
        configure_logging(logging_config)


def _die_with_parent() -> None:
    """On Linux, a worker is killed with the run that started it: a killed ``kedro run`` leaves no
    orphan finishing a node nobody will record."""
    import ctypes
    import signal
    import sys

    if sys.platform.startswith("linux"):
        pr_set_pdeathsig = 1
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL)


def run_pickled_node(payload: bytes) -> dict:
    """:func:`run_node_timed` on a ``(node, catalog, is_async, run_id)`` pickled by the caller (a
    snapshot of the catalog as it was when the node was submitted)."""
    import pickle

    return run_node_timed(*pickle.loads(payload))
