"""The ``map_localization`` pipeline: day and night test frames localized against the day maps
(one per feature configuration), night frames as they are, with feature-level baselines and as
every translation method converted them, once per evaluation protocol; the protocols' tables
stacked, and the benchmark's pose files per map, input and retrieval."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.parallel import MULTICORE
from night_pipeline.pipelines.map_localization.nodes import (
    localize_on_map,
    map_localization_poses,
    summarise_map_localization,
)
from night_pipeline.pipelines.protocol_namespaces import per_protocol, stack_node
from night_pipeline.protocols import PROTOCOLS
from night_pipeline.stages import READS_ABSENT

SHARED_INPUTS = {"sfm_maps", "frame_index", "raw_cameras"}
PARAMETERS = {
    "params:map_localization.run",
    "params:map_localization.evaluation",
    "params:map_localization.submission",
}


def protocol_pipeline() -> Pipeline:
    return Pipeline(
        [
            Node(
                localize_on_map,
                [
                    "sfm_maps",
                    "frame_index",
                    "protocol_split",
                    "converted_frames",
                    "converted_patches",
                    "patches",
                    "params:map_localization.run",
                    "raw_cameras",
                ],
                "map_localization_errors",
                name="localize_on_map",
                tags=[READS_ABSENT, MULTICORE],  # patches are absent for a drive without labels
            ),
            Node(
                summarise_map_localization,
                ["map_localization_errors", "params:map_localization.evaluation"],
                ["map_localization", "map_localization_figure@plot"],
                name="summarise_map_localization",
            ),
            Node(
                map_localization_poses,
                ["map_localization_errors", "frame_index", "params:map_localization.submission"],
                "map_localization_poses",
                name="write_map_localization_poses",
            ),
        ]
    )


def create_pipeline(protocols: tuple[str, ...] = PROTOCOLS, **kwargs) -> Pipeline:
    stage = per_protocol(protocol_pipeline(), SHARED_INPUTS, PARAMETERS, protocols)
    stacked = Pipeline([stack_node("map_localization", "map_localization", protocols)])
    return (stage + stacked).tag(["localization", "map_localization"])
