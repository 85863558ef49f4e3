"""Mask R-CNN instance segmentation: training, evaluation, inference (a modular, namespaced pipeline)."""

from night_pipeline.pipelines.segmentation.pipeline import create_pipeline

__all__ = ["create_pipeline"]
