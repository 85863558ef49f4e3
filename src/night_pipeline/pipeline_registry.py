"""Project pipelines."""

from kedro.framework.project import find_pipelines
from kedro.pipeline import Pipeline

from night_pipeline.pipelines import COMPOSITES


def register_pipelines() -> dict[str, Pipeline]:
    """Register every pipeline found under ``night_pipeline.pipelines``.

    ``__default__`` runs every stage; the data flow puts the synthetic drive first (ingestion reads
    the metadata the renderer publishes once its frames exist). The composites are packages of
    their own (``from_ingestion``: everything but the generator, for a user's own data in
    ``01_raw``; ``paper``: the seeds' two Mask R-CNN models instead of the demo's one, run with
    ``kedro run --env paper --pipeline paper``), so they load whether Kedro loads every pipeline
    or only the one a run names; they never enter ``__default__``.
    """
    pipelines = find_pipelines(raise_errors=True)
    stages = (p for name, p in pipelines.items() if name not in COMPOSITES)
    pipelines["__default__"] = sum(stages, Pipeline([]))
    return pipelines
