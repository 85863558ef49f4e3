"""Runners of the project: incremental by default (``kedro run``), Dask for a cluster."""

from night_pipeline.runners.incremental import IncrementalRunner

__all__ = ["DaskRunner", "IncrementalRunner"]


def __getattr__(name: str):
    if name == "DaskRunner":  # dask is only imported when asked for
        from night_pipeline.runners.dask_runner import DaskRunner

        return DaskRunner
    raise AttributeError(name)
