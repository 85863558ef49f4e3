"""Masks of potentially moving objects."""

from night_pipeline.pipelines.masking.pipeline import create_pipeline

__all__ = ["create_pipeline"]
