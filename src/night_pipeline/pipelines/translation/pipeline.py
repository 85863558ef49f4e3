"""The ``translation`` pipeline: every configured night-to-day method, fitted and applied."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.pipelines.translation.nodes import (
    convert_test_set,
    fit_translators,
    plot_translation_losses,
)
from night_pipeline.stages import READS_ABSENT


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                fit_translators,
                ["patches", "patch_pairs", "frame_pairs", "frame_index", "data_split", "params:translation"],
                ["translators", "translation_losses"],
                name="fit_translators",
                tags=[READS_ABSENT],  # patches are absent for a drive without labels
            ),
            Node(
                convert_test_set,
                [
                    "translators",
                    "patches",
                    "patch_pairs",
                    "frame_pairs",
                    "frame_index",
                    "data_split",
                    "params:translation",
                ],
                ["converted_patches", "converted_frames"],
                name="convert_test_set",
                tags=[READS_ABSENT],  # patches are absent for a drive without labels
            ),
            Node(
                plot_translation_losses,
                "translation_losses",
                "translation_loss_figure@plot",
                name="plot_translation_losses",
            ),
        ],
        tags=["translation"],
    )
