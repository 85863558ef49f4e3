"""Structure-based localization against the day map, day control and night inputs compared."""

from night_pipeline.pipelines.map_localization.pipeline import create_pipeline

__all__ = ["create_pipeline"]
