"""Annotation import (COCO, LabelMe, CVAT), class map, validation, split by place, label transfer."""
