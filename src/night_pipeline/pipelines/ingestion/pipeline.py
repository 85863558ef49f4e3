"""The ``ingestion`` pipeline: list, decode and validate frames into the ``frame_index``."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.parallel import MULTICORE
from night_pipeline.pipelines.ingestion.nodes import build_frame_index, inspect_listed_frames, list_frames


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(list_frames, ["raw_traversals", "raw_metadata", "raw_frames", "params:ingestion"],
                 "ingestion_listing",
                 name="list_frames"),
            Node(inspect_listed_frames, ["ingestion_listing", "params:ingestion"], "ingestion_inspection",
                 name="inspect_frames", tags=[MULTICORE]),
            Node(build_frame_index, ["ingestion_inspection", "raw_cameras", "params:ingestion"],
                 ["frame_index", "ingestion_report"], name="build_frame_index"),
        ],
        tags=["ingestion"],
    )
