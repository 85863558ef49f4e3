"""The 3-D day map: features, pairs from known poses, verified matches, pycolmap triangulation."""

from night_pipeline.pipelines.mapping.pipeline import create_pipeline

__all__ = ["create_pipeline"]
