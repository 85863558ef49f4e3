"""Project pipelines."""

from kedro.framework.project import find_pipelines
from kedro.pipeline import Pipeline


def register_pipelines() -> dict[str, Pipeline]:
    """Register every pipeline found under ``night_pipeline.pipelines``.

    ``__default__`` runs them all; the data flow puts the synthetic drive first (ingestion reads
    the metadata the renderer publishes once its frames exist). ``from_ingestion`` is everything
    except the generator, for a user's own data in ``01_raw``.
    """
    pipelines = find_pipelines(raise_errors=True)
    pipelines["__default__"] = sum(pipelines.values(), Pipeline([]))
    pipelines["from_ingestion"] = sum(
        (p for name, p in pipelines.items() if name not in {"synthetic", "__default__"}),
        Pipeline([]),
    )
    return pipelines
