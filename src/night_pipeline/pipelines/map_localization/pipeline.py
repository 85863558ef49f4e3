"""The ``map_localization`` pipeline: day and night test frames localized against the day map,
night frames as they are, with feature-level baselines and as every translation method converted them."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.pipelines.map_localization.nodes import localize_on_map, summarise_map_localization


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                localize_on_map,
                [
                    "sfm_map",
                    "frame_index",
                    "data_split",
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
        ],
        tags=["localization", "map_localization"],
    )
