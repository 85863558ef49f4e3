"""The ``patches`` pipeline: paired night/day traffic-sign patches and street-lamp locations."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.pipelines.patches.nodes import (
    check_translation_sizes,
    collect_semantic_objects,
    extract_patch_pairs,
    locate_street_lamps,
)


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                check_translation_sizes,
                ["params:patches", "params:translation"],
                "translation_size_check",
                name="check_translation_sizes",
            ),
            Node(
                collect_semantic_objects,
                ["frame_index", "annotations", "instances", "data_split", "params:patches"],
                "semantic_objects",
                name="collect_semantic_objects",
            ),
            Node(
                extract_patch_pairs,
                [
                    "semantic_objects",
                    "frame_index",
                    "frame_pairs",
                    "params:patches",
                    "translation_size_check",
                ],
                ["patch_pairs", "patches", "patches_report"],
                name="extract_patch_pairs",
            ),
            Node(
                locate_street_lamps,
                ["semantic_objects", "frame_index", "raw_cameras", "params:patches"],
                "street_lamps",
                name="locate_street_lamps",
            ),
        ],
        tags=["patches"],
    )
