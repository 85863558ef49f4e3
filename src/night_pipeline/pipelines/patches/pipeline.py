"""The ``patches`` pipeline: paired night/day traffic-sign patches, per evaluation protocol, and
street-lamp locations."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.parallel import MULTICORE
from night_pipeline.pipelines.patches.nodes import (
    check_translation_sizes,
    collect_semantic_objects,
    extract_control_patch_pairs,
    extract_patch_pairs,
    locate_street_lamps,
    select_protocol_instances,
    split_for_protocol,
)
from night_pipeline.pipelines.protocol_namespaces import per_protocol
from night_pipeline.protocols import PROTOCOLS

SHARED_INPUTS = {
    "frame_index",
    "data_split",
    "instances",
    "annotations",
    "frame_pairs",
    "control_frame_pairs",
    "translation_size_check",
}


def protocol_pipeline() -> Pipeline:
    """One protocol's split, objects and patch pairs (namespaced by :func:`create_pipeline`)."""
    return Pipeline(
        [
            Node(
                split_for_protocol,
                ["frame_index", "data_split", "params:protocol"],
                "protocol_split",
                name="split_for_protocol",
            ),
            Node(
                select_protocol_instances,
                ["instances", "annotations", "params:protocol"],
                "protocol_instances",
                name="select_protocol_instances",
            ),
            Node(
                collect_semantic_objects,
                ["frame_index", "annotations", "protocol_instances", "protocol_split", "params:patches"],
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
                    "params:protocol",
                    "translation_size_check",
                ],
                ["patch_pairs", "patches", "patches_report"],
                name="extract_patch_pairs", tags=[MULTICORE],
            ),
            Node(
                extract_control_patch_pairs,
                [
                    "semantic_objects",
                    "frame_index",
                    "control_frame_pairs",
                    "patches",
                    "params:patches",
                    "params:protocol",
                ],
                ["control_patch_pairs", "control_patches"],
                name="extract_control_patch_pairs", tags=[MULTICORE],
            ),
        ]
    )


def create_pipeline(protocols: tuple[str, ...] = PROTOCOLS, **kwargs) -> Pipeline:
    shared = Pipeline(
        [
            Node(
                check_translation_sizes,
                ["params:patches", "params:translation"],
                "translation_size_check",
                name="check_translation_sizes",
            ),
            Node(  # lamps of the split by place: test-frame labels stay unseen
                locate_street_lamps,
                [f"{PROTOCOLS[0]}.semantic_objects", "frame_index", "raw_cameras", "params:patches"],
                "street_lamps",
                name="locate_street_lamps",
            ),
        ]
    )
    stage = per_protocol(protocol_pipeline(), SHARED_INPUTS, {"params:patches"}, protocols)
    return (shared + stage).tag("patches")
