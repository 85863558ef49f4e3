"""The ``masking`` pipeline: masks of potentially moving objects, stored once per frame."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.pipelines.masking.nodes import (
    build_dynamic_masks,
    compute_channel_statistics,
    compute_masking_metrics,
)


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(build_dynamic_masks, ["frame_index", "instances", "params:masking"],
                 ["dynamic_masks", "mask_stats"], name="build_dynamic_masks"),
            Node(compute_masking_metrics,
                 ["mask_stats", "instances", "annotations", "frame_index", "params:masking"],
                 "masking_metrics", name="compute_masking_metrics"),
            Node(compute_channel_statistics, ["frame_index", "params:masking"], "channel_statistics",
                 name="compute_channel_statistics"),
        ],
        tags=["masking"],
    )
