"""The ``report`` pipeline: last in the default run."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.pipelines.report.nodes import build_report
from night_pipeline.protocols import PROTOCOLS
from night_pipeline.stages import READS_ABSENT

FIRST = PROTOCOLS[0]  # the report's figures and per-stage reports are those of the first protocol


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                build_report,
                {
                    "params": "params:report",
                    "stage_plan": "stage_plan",
                    "ingestion_report": "ingestion_report",
                    "pairing_metrics": "pairing_metrics",
                    "annotation_report": "annotation_report",
                    "segmentation_metrics": "segmentation_metrics",
                    "masking_metrics": "masking_metrics",
                    "patches_report": f"{FIRST}.patches_report",
                    "translation_losses": f"{FIRST}.translation_losses",
                    "translation_loss_figure": f"{FIRST}.translation_loss_figure@png",
                    "matching_table": "matching_table",
                    "frame_matching_table": "frame_matching_table",
                    "matching_verdict": "matching_verdict",
                    "patch_grid": f"{FIRST}.patch_grid_figure@png",
                    "verified_counts": f"{FIRST}.verified_counts_figure@png",
                    "example_matches": f"{FIRST}.example_matches_figure@png",
                    "pose_table": "pose_table",
                    "night_localization": "night_localization",
                    "map_report": "map_report",
                    "map_localization": "map_localization",
                    "map_localization_figure": f"{FIRST}.map_localization_figure@png",
                    "pose_error_figures": "pose_error_figures@png",
                    "saliency_figures": "saliency_figures@png",
                    "saliency_report": "saliency_report",
                },
                "report_html",
                name="build_report",
                tags=[READS_ABSENT],  # a left-out stage's section says why
            )
        ],
        tags=["report"],
    )
