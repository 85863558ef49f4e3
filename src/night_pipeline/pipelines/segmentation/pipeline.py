"""The ``segmentation`` pipeline: a modular Mask R-CNN pipeline, one namespaced instance per model.

``create_pipeline(namespaces=("semantic", "dynamic"))`` trains, evaluates and runs two models (their
parameters under ``segmentation.models.<name>``; the model is ``<name>.segmentation_model``, its
tables ``segmentation_instances_<name>`` and ``segmentation_metrics_<name>``, all via catalog factories);
the default is one model, ``detector``, serving the semantic and the dynamic role. ``instances`` and
``segmentation_metrics`` collect all models.
"""

from kedro.pipeline import Node, Pipeline, pipeline

from night_pipeline.parallel import MULTICORE
from night_pipeline.pipelines.segmentation.nodes import (
    collect_segmentation_metrics,
    evaluate_segmentation_model,
    predict_instances,
    select_instances,
    train_segmentation_model,
)

SHARED_INPUTS = {"frame_index", "annotations", "data_split", "stage_plan"}
DEFAULT_NAMESPACES = ("detector",)


def model_pipeline() -> Pipeline:
    """One model: train, evaluate, infer (free names: ``segmentation_model``, ``segmentation_model_metrics``,
    ``model_instances``; parameters ``params:segmentation`` and ``params:model``)."""
    return Pipeline(
        [
            Node(
                train_segmentation_model,
                [
                    "frame_index",
                    "annotations",
                    "data_split",
                    "stage_plan",
                    "params:segmentation",
                    "params:model",
                ],
                "segmentation_model",
                name="train_segmentation_model", tags=[MULTICORE],
            ),
            Node(
                evaluate_segmentation_model,
                [
                    "segmentation_model",
                    "frame_index",
                    "annotations",
                    "data_split",
                    "stage_plan",
                    "params:segmentation",
                    "params:model",
                ],
                "segmentation_model_metrics",
                name="evaluate_segmentation_model", tags=[MULTICORE],
            ),
            Node(
                predict_instances,
                ["segmentation_model", "frame_index", "params:segmentation", "params:model"],
                "model_instances",
                name="predict_instances", tags=[MULTICORE],
            ),
        ]
    )


def create_pipeline(namespaces: tuple[str, ...] | list[str] = DEFAULT_NAMESPACES, **kwargs) -> Pipeline:
    """One namespaced instance of ``model_pipeline`` per name, and the nodes that collect them."""
    if not namespaces:
        raise ValueError("segmentation: at least one model namespace is needed")
    instances = [
        pipeline(
            model_pipeline(),
            namespace=ns,
            inputs=SHARED_INPUTS,
            outputs={
                "model_instances": f"segmentation_instances_{ns}",
                "segmentation_model_metrics": f"segmentation_metrics_{ns}",
            },
            parameters={
                "params:segmentation": "params:segmentation",
                "params:model": f"params:segmentation.models.{ns}",
            },
        )
        for ns in namespaces
    ]
    collect = Pipeline(
        [
            Node(
                select_instances,
                [
                    "annotations",
                    "params:segmentation",
                    *[f"segmentation_instances_{ns}" for ns in namespaces],
                ],
                "instances",
                name="select_instances",
            ),
            Node(
                collect_segmentation_metrics,
                ["params:segmentation", *[f"segmentation_metrics_{ns}" for ns in namespaces]],
                "segmentation_metrics",
                name="collect_segmentation_metrics",
            ),
        ]
    )
    return sum(instances, Pipeline([])) + collect
