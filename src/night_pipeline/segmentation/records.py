"""What the segmentation stage reads and writes, without torch: the frame record a dataset is
built from and the columns of the ``instances`` table (so registering the pipelines, which every
``kedro`` command does, imports neither torch nor torchvision)."""

from __future__ import annotations

from dataclasses import dataclass, field

INSTANCE_COLUMNS = [
    "frame_id",
    "class",
    "score",
    "x0",
    "y0",
    "x1",
    "y1",
    "rle",
    "height",
    "width",
    "source",
    "model",
]


@dataclass
class FrameRecord:
    """One frame: where its image is, its condition, and its instances (label index >= 1, COCO RLE)."""

    frame_id: str
    path: str
    condition: str = ""
    labels: list[int] = field(default_factory=list)
    rles: list[dict] = field(default_factory=list)
