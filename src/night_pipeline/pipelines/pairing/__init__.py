"""Pairing of night frames with day frames of the same place."""

from night_pipeline.pipelines.pairing.pipeline import create_pipeline

__all__ = ["create_pipeline"]
