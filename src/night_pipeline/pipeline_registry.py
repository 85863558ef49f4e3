"""Project pipelines."""

from kedro.framework.project import find_pipelines
from kedro.pipeline import Pipeline

from night_pipeline.pipelines import segmentation

PAPER_MODELS = ("semantic", "dynamic")


def register_pipelines() -> dict[str, Pipeline]:
    """Register every pipeline found under ``night_pipeline.pipelines``.

    ``__default__`` runs them all; the data flow puts the synthetic drive first (ingestion reads
    the metadata the renderer publishes once its frames exist). ``from_ingestion`` is everything
    except the generator, for a user's own data in ``01_raw``. ``paper`` is ``__default__`` with
    the seeds' two Mask R-CNN models (the thesis's *semantic* one and the masking study's *dynamic*
    one, each under its Kedro namespace) instead of the demo's single ``detector``: run it with
    ``kedro run --env paper --pipeline paper``.
    """
    pipelines = find_pipelines(raise_errors=True)
    pipelines["__default__"] = sum(pipelines.values(), Pipeline([]))
    pipelines["from_ingestion"] = sum(
        (p for name, p in pipelines.items() if name not in {"synthetic", "__default__"}),
        Pipeline([]),
    )
    combined = {"segmentation", "__default__", "from_ingestion"}
    others = (p for name, p in pipelines.items() if name not in combined)
    pipelines["paper"] = sum(others, Pipeline([])) + segmentation.create_pipeline(namespaces=PAPER_MODELS)
    return pipelines
