"""The ``night_localization`` pipeline: the unmasked-trained pose regressor on the night test frames
as they are and as every translation method converted them, once per evaluation protocol, and
the protocols' tables stacked."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.pipelines.night_localization.nodes import evaluate_night_localization
from night_pipeline.pipelines.protocol_namespaces import per_protocol, stack_node
from night_pipeline.protocols import PROTOCOLS

SHARED_INPUTS = {"pose_models_ut", "frame_index", "channel_statistics"}
PARAMETERS = ("regressor", "evaluation", "night", "image_root")


def protocol_pipeline() -> Pipeline:
    return Pipeline(
        [
            Node(
                evaluate_night_localization,
                [
                    "pose_models_ut",
                    "converted_frames",
                    "frame_index",
                    "channel_statistics",
                    *[f"params:localization.{p}" for p in PARAMETERS],
                    "params:protocol",
                ],
                ["night_localization", "night_localization_errors"],
                name="evaluate_night_localization",
            ),
        ]
    )


def create_pipeline(protocols: tuple[str, ...] = PROTOCOLS, **kwargs) -> Pipeline:
    parameters = {f"params:localization.{p}" for p in PARAMETERS}
    stage = per_protocol(protocol_pipeline(), SHARED_INPUTS, parameters, protocols)
    stacked = Pipeline([stack_node("night_localization", "night_localization", protocols)])
    return (stage + stacked).tag(["localization", "night_localization"])
