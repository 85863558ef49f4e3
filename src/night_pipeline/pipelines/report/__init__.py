"""The self-contained HTML report."""

from night_pipeline.pipelines.report.pipeline import create_pipeline

__all__ = ["create_pipeline"]
