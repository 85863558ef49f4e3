"""Ingestion of day and night traversals into the ``frame_index``."""

from night_pipeline.pipelines.ingestion.pipeline import create_pipeline

__all__ = ["create_pipeline"]
