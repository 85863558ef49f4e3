"""Annotation import, validation, split by place and label transfer."""

from night_pipeline.pipelines.annotation.pipeline import create_pipeline

__all__ = ["create_pipeline"]
