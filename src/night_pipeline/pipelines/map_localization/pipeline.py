"""The ``map_localization`` pipeline: day and night test frames localized against the day map,
night frames as they are, with feature-level baselines and as every translation method converted
them, once per evaluation protocol, and the protocols' tables stacked."""

from kedro.pipeline import Node, Pipeline, pipeline

from night_pipeline.pipelines.evaluation.nodes import stack_protocol_tables
from night_pipeline.pipelines.map_localization.nodes import localize_on_map, summarise_map_localization
from night_pipeline.protocols import PROTOCOLS
from night_pipeline.stages import READS_ABSENT

SHARED_INPUTS = {"sfm_map", "frame_index"}
PARAMETERS = {p: p for p in ("params:map_localization.run", "params:map_localization.evaluation")}


def protocol_pipeline() -> Pipeline:
    return Pipeline(
        [
            Node(
                localize_on_map,
                [
                    "sfm_map",
                    "frame_index",
                    "protocol_split",
                    "converted_frames",
                    "converted_patches",
                    "patches",
                    "params:map_localization.run",
                ],
                "map_localization_errors",
                name="localize_on_map",
            ),
            Node(
                summarise_map_localization,
                ["map_localization_errors", "params:map_localization.evaluation"],
                ["map_localization", "map_localization_figure@plot"],
                name="summarise_map_localization",
            ),
        ]
    )


def create_pipeline(protocols: tuple[str, ...] = PROTOCOLS, **kwargs) -> Pipeline:
    per_protocol = [
        pipeline(protocol_pipeline(), namespace=name, inputs=SHARED_INPUTS, parameters=PARAMETERS)
        for name in protocols
    ]
    stacked = Pipeline(
        [
            Node(
                stack_protocol_tables,
                {name: f"{name}.map_localization" for name in protocols},
                "map_localization",
                name="stack_map_localizations",
                tags=[READS_ABSENT],  # a protocol the drive cannot run is absent
            )
        ]
    )
    return (sum(per_protocol, Pipeline([])) + stacked).tag(["localization", "map_localization"])
