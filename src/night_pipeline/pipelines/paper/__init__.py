"""The default run with the seeds' two Mask R-CNN models (``kedro run --env paper --pipeline paper``)."""

from night_pipeline.pipelines.paper.pipeline import PAPER_MODELS, create_pipeline

__all__ = ["PAPER_MODELS", "create_pipeline"]
