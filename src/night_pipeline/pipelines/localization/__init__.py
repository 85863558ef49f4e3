"""Camera pose regression with and without masking of dynamic objects (the masking study)."""

from night_pipeline.pipelines.localization.pipeline import create_pipeline

__all__ = ["create_pipeline"]
