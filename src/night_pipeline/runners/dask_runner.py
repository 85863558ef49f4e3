"""``DaskRunner``: the pipeline's nodes as tasks on a ``dask.distributed`` cluster.

Each node becomes one task whose dependencies are the tasks of the nodes it reads from; the
Dask scheduler places the tasks on the workers. Workers share nothing but storage, so every
intermediate dataset (made by one node, read by another) must be persisted: that is checked
before anything runs, with the names of the datasets that are not (Kedro's documented Dask
recipe silently breaks on Kedro 1.x in that case).

Where the cluster is:

- ``address`` (``kedro run --runner night_pipeline.runners.DaskRunner
  --runner-params address=tcp://scheduler:8786``), else
- Dask's own configuration ``scheduler-address`` (``DASK_SCHEDULER_ADDRESS`` or
  ``~/.config/dask/*.yaml``), else
- a ``LocalCluster`` of ``n_workers`` processes (default 2) with one thread each, started for the
  run and closed after it.

For a real cluster the catalog's paths must be on storage every worker sees (a shared file
system or an object store, e.g. ``data_root: s3://bucket/night``), see docs/platform.md.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from kedro.pipeline import Pipeline
from kedro.runner import AbstractRunner

from night_pipeline.runners._datasets import MEMORY, kind_of
from night_pipeline.runners._worker import hand_to_hooks, run_node_timed

if TYPE_CHECKING:
    from kedro.pipeline.node import Node


class NotPersistedError(ValueError):
    """An intermediate dataset would only live in one worker's memory."""


def non_persisted_intermediates(pipeline: Pipeline, catalog: Any) -> dict[str, tuple[list[str], list[str]]]:
    """``dataset -> (producers, consumers)`` for every in-memory dataset passed between nodes."""
    producers: dict[str, list[str]] = {}
    consumers: dict[str, list[str]] = {}
    for node in pipeline.nodes:
        for out in node.outputs:
            producers.setdefault(out, []).append(node.name)
        for inp in node.inputs:
            consumers.setdefault(inp, []).append(node.name)
    return {
        name: (producers[name], consumers[name])
        for name in sorted(set(producers) & set(consumers))
        if kind_of(catalog, name) == MEMORY
    }


def check_persisted(pipeline: Pipeline, catalog: Any) -> None:
    """Raise :class:`NotPersistedError` naming every intermediate that is not persisted."""
    missing = non_persisted_intermediates(pipeline, catalog)
    if missing:
        lines = [
            f"  - {name} (made by {', '.join(p)}; read by {', '.join(c)})" for name, (p, c) in missing.items()
        ]
        raise NotPersistedError(
            "DaskRunner runs every node in its own task on any worker, so datasets passed between nodes "
            "must be persisted (workers share storage, not memory). Not persisted:\n"
            + "\n".join(lines)
            + "\nDeclare them in the catalog with a persisted type (e.g. pickle.PickleDataset under "
            "${globals:data_root}/02_intermediate/), or run these pipelines with another runner."
        )


def _run_node_on_worker(node: Node, catalog: Any, is_async: bool, run_id: str | None, *deps: Any) -> dict:
    """Run one node in a worker (the dependencies only order it); its report names the worker."""
    del deps
    report = run_node_timed(node, catalog, is_async, run_id)
    try:
        from distributed import get_worker

        report["worker"] = get_worker().address
    except (ImportError, ValueError):
        report["worker"] = "local"
    return report


class DaskRunner(AbstractRunner):
    """Runs a pipeline's nodes as tasks on a ``dask.distributed`` cluster.

    Args:
        address: scheduler address; default: Dask's ``scheduler-address`` config, else a LocalCluster.
        n_workers: worker processes of the LocalCluster (ignored with an address).
        is_async: load and save a node's datasets with threads.
        client_kwargs: extra arguments of ``distributed.Client``.
    """

    def __init__(
        self,
        address: str | None = None,
        n_workers: int | str = 2,
        is_async: bool = False,
        client_kwargs: dict | None = None,
    ):
        super().__init__(is_async=is_async)
        self.address = address
        self.n_workers = int(n_workers)
        self.client_kwargs = dict(client_kwargs or {})
        self.node_reports: dict[str, dict] = {}

    def run(self, pipeline: Pipeline, catalog: Any, hook_manager: Any = None, run_id: str | None = None,
            only_missing_outputs: bool = False) -> dict[str, Any]:
        for ds in pipeline.datasets():
            catalog.get(ds, fallback_to_runtime_pattern=True)
        check_persisted(pipeline, catalog)
        return super().run(pipeline, catalog, hook_manager, run_id, only_missing_outputs)

    def _get_executor(self, max_workers: int) -> None:
        return None

    def _client(self):
        import dask
        from distributed import Client, LocalCluster

        address = self.address or dask.config.get("scheduler-address", None)
        if address:
            return Client(address, **self.client_kwargs), None
        cluster = LocalCluster(n_workers=self.n_workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        return Client(cluster, **self.client_kwargs), cluster

    def _run(
        self, pipeline: Pipeline, catalog: Any, hook_manager: Any = None, run_id: str | None = None
    ) -> None:
        from distributed import as_completed

        client, cluster = self._client()
        try:
            deps = pipeline.node_dependencies
            futures: dict[Node, Any] = {}
            for node in pipeline.nodes:  # topological: dependencies are submitted first
                futures[node] = client.submit(
                    _run_node_on_worker, node, catalog, self._is_async, run_id,
                    *(futures[d] for d in deps[node]), key=f"{node.name}-{run_id or id(self)}", pure=False,
                )
            done = 0
            for future in as_completed(list(futures.values())):
                report = future.result()  # re-raises a node's error here
                self.node_reports[report["node"]] = report
                hand_to_hooks(hook_manager, report)
                done += 1
                self._logger.info("Completed %s on %s (%d of %d)", report["node"], report["worker"], done,
                                  len(futures))
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
