"""Night-to-day translation: the patch pix2pix of the thesis and its baselines."""

from night_pipeline.pipelines.translation.pipeline import create_pipeline

__all__ = ["create_pipeline"]
