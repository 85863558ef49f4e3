"""The ``translation`` pipeline: every configured night-to-day method, fitted and applied, once per
evaluation protocol (each in the namespace of its name)."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.parallel import MULTICORE
from night_pipeline.pipelines.protocol_namespaces import per_protocol
from night_pipeline.pipelines.translation.nodes import (
    convert_test_set,
    fit_translators,
    plot_translation_losses,
)
from night_pipeline.protocols import PROTOCOLS
from night_pipeline.stages import READS_ABSENT

SHARED_INPUTS = {"frame_pairs", "frame_index"}
QUERIES = "params:map_localization.run.queries"  # which night frames map_localization queries


def protocol_pipeline() -> Pipeline:
    data = ["patches", "patch_pairs", "frame_pairs", "frame_index", "protocol_split"]
    return Pipeline(
        [
            Node(
                fit_translators,
                [*data, "params:translation", "params:protocol"],
                ["translators", "translation_losses"],
                name="fit_translators",
                tags=[READS_ABSENT, MULTICORE],  # patches are absent for a drive without labels
            ),
            Node(
                convert_test_set,
                ["translators", *data, "params:translation", "params:protocol", QUERIES],
                ["converted_patches", "converted_frames"],
                name="convert_test_set",
                tags=[READS_ABSENT, MULTICORE],  # patches are absent for a drive without labels
            ),
            Node(
                plot_translation_losses,
                "translation_losses",
                "translation_loss_figure@plot",
                name="plot_translation_losses",
            ),
        ]
    )


def create_pipeline(protocols: tuple[str, ...] = PROTOCOLS, **kwargs) -> Pipeline:
    stage = per_protocol(protocol_pipeline(), SHARED_INPUTS, {"params:translation", QUERIES}, protocols)
    return stage.tag("translation")
