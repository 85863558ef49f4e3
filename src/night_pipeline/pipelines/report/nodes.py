"""The ``report`` node: every stage's result, by name (``pipeline.py`` maps them), into the page of
``night_pipeline.reporting.report``."""

from night_pipeline.reporting import report


def build_report(params: dict, stage_plan: dict, **results) -> str:
    return report.build_report(params, stage_plan, report.StageResults(**results))
