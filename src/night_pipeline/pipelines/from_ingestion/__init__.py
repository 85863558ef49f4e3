"""Every stage except the synthetic generator: the run for a user's own data in ``01_raw``."""

from night_pipeline.pipelines.from_ingestion.pipeline import create_pipeline

__all__ = ["create_pipeline"]
