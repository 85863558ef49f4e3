"""Evaluation of night-to-day conversion."""

from night_pipeline.pipelines.evaluation.pipeline import create_pipeline

__all__ = ["create_pipeline"]
