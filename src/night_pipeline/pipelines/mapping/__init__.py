"""The 3-D day map: features, pairs from known poses, verified matches, pycolmap triangulation
(or, without poses, SfM from the images)."""

from night_pipeline.pipelines.mapping.pipeline import create_pipeline

__all__ = ["create_pipeline"]
