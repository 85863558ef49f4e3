"""The ``report`` node: ``night_pipeline.reporting.report.build_report`` itself (one input per
stage's result, mapped by name in ``pipeline.py``)."""

from night_pipeline.reporting.report import build_report

__all__ = ["build_report"]
