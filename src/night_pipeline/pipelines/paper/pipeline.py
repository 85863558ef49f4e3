"""``paper``: every stage, with the thesis's *semantic* Mask R-CNN and the masking study's
*dynamic* one, each under its Kedro namespace, instead of the demo's single ``detector``."""

from kedro.pipeline import Pipeline

from night_pipeline.pipelines import segmentation, stage_pipelines

PAPER_MODELS = ("semantic", "dynamic")


def create_pipeline(**kwargs) -> Pipeline:
    others = stage_pipelines(exclude=("segmentation",)).values()
    return sum(others, Pipeline([])) + segmentation.create_pipeline(namespaces=PAPER_MODELS)
