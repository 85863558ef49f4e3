"""The ``night_localization`` pipeline: the unmasked-trained pose regressor on the night test frames
as they are and as every translation method converted them, once per evaluation protocol, and
the protocols' tables stacked."""

from kedro.pipeline import Node, Pipeline, pipeline

from night_pipeline.pipelines.evaluation.nodes import stack_protocol_tables
from night_pipeline.pipelines.night_localization.nodes import evaluate_night_localization
from night_pipeline.protocols import PROTOCOLS
from night_pipeline.stages import READS_ABSENT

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
    per_protocol = [
        pipeline(
            protocol_pipeline(),
            namespace=name,
            inputs=SHARED_INPUTS,
            parameters={
                **{f"params:localization.{p}": f"params:localization.{p}" for p in PARAMETERS},
                "params:protocol": f"params:protocols.{name}",
            },
        )
        for name in protocols
    ]
    stacked = Pipeline(
        [
            Node(
                stack_protocol_tables,
                {name: f"{name}.night_localization" for name in protocols},
                "night_localization",
                name="stack_night_localizations",
                tags=[READS_ABSENT],  # a protocol the drive cannot run is absent
            )
        ]
    )
    return (sum(per_protocol, Pipeline([])) + stacked).tag(["localization", "night_localization"])
