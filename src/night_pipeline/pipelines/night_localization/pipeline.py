"""The ``night_localization`` pipeline (one node): the unmasked-trained pose regressor on the
night test frames as they are and as every translation method converted them."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.pipelines.night_localization.nodes import evaluate_night_localization


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                evaluate_night_localization,
                [
                    "pose_models_ut",
                    "converted_frames",
                    "frame_index",
                    "channel_statistics",
                    "params:localization.regressor",
                    "params:localization.evaluation",
                    "params:localization.night",
                    "params:localization.image_root",
                ],
                ["night_localization", "night_localization_errors"],
                name="evaluate_night_localization",
            ),
        ],
        tags=["localization", "night_localization"],
    )
