"""Paired night/day patches of semantic objects, and street-lamp locations."""

from night_pipeline.pipelines.patches.pipeline import create_pipeline

__all__ = ["create_pipeline"]
