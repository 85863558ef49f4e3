"""``from_ingestion``: every stage but ``synthetic`` (``kedro run --pipelines from_ingestion``)."""

from kedro.pipeline import Pipeline

from night_pipeline.pipelines import stage_pipelines


def create_pipeline(**kwargs) -> Pipeline:
    return sum(stage_pipelines(exclude=("synthetic",)).values(), Pipeline([]))
