"""A COCO source nested 100,000 levels deep: an error naming the file, not a bare RecursionError."""

import pytest

from night_pipeline.annotation.importers import AnnotationFormatError, load_partition, read_labels


def test_deep_json_names_the_file(tmp_path):
    path = tmp_path / "labels.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(AnnotationFormatError, match=r"labels\.json: JSON nested too deeply"):
        read_labels("coco", path)


def test_a_partition_loader_that_recurses_names_the_file(tmp_path):
    def loader():
        raise RecursionError("maximum recursion depth exceeded")

    with pytest.raises(AnnotationFormatError, match=r"t0/instances_coco\.json: JSON nested too deeply"):
        load_partition(loader, tmp_path / "t0" / "instances_coco.json")
