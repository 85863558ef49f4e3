"""Localization at night: the UT pose regressor on night frames as they are and as each
night-to-day translation method converted them, beside the day frames of the same places."""

from night_pipeline.pipelines.night_localization.pipeline import create_pipeline

__all__ = ["create_pipeline"]
