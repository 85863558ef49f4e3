"""The ``annotation`` pipeline: labels from labelling tools into one canonical set, split and transfer."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.pipelines.annotation.nodes import (
    import_annotations,
    plan_stages,
    report_annotations,
    split_frames,
    transfer_day_labels,
)


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                import_annotations,
                ["raw_annotations", "frame_index", "params:annotation"],
                ["annotations", "annotation_import_report"],
                name="import_annotations",
            ),
            Node(
                split_frames,
                ["frame_index", "params:annotation"],
                ["data_split", "data_split_summary"],
                name="split_frames_by_place",
            ),
            Node(
                transfer_day_labels,
                ["annotations", "frame_pairs", "params:annotation"],
                ["transferred_annotations", "label_transfer_report"],
                name="transfer_day_labels",
            ),
            Node(
                plan_stages,
                [
                    "frame_index",
                    "annotations",
                    "data_split",
                    "params:mapping.traversal",
                    "params:segmentation.models",
                    "params:protocols",
                    "params:mapping.sfm",
                ],
                "stage_plan",
                name="plan_stages",
            ),
            Node(
                report_annotations,
                ["annotation_import_report", "data_split_summary", "label_transfer_report"],
                "annotation_report",
                name="report_annotations",
            ),
        ],
        tags=["annotation"],
    )
