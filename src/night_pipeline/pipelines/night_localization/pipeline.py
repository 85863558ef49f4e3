"""The ``night_localization`` pipeline (one node). It needs ``converted_frames`` from the
translation pipeline; until that dataset is produced, ``CONVERTED_FRAMES_AVAILABLE`` is False and
the pipeline is empty, so the default run does not ask for an input nothing writes."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.pipelines.night_localization.nodes import evaluate_night_localization

CONVERTED_FRAMES_AVAILABLE = False


def night_localization_pipeline() -> Pipeline:
    return Pipeline(
        [
            Node(
                evaluate_night_localization,
                [
                    "pose_models_ut",
                    "converted_frames",
                    "frame_index",
                    "channel_statistics",
                    "params:localization",
                ],
                ["night_localization", "night_localization_errors"],
                name="evaluate_night_localization",
            ),
        ],
        tags=["localization", "night_localization"],
    )


def create_pipeline(**kwargs) -> Pipeline:
    return night_localization_pipeline() if CONVERTED_FRAMES_AVAILABLE else Pipeline([])
