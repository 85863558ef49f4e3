"""night_pipeline: Kedro pipelines for image-based localization at night."""

__version__ = "0.1.0"
