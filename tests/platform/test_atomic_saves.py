"""Atomic saves reach every dataset the project's catalog saves; the pieces they are made of.

The disk-full cases themselves are in ``tests/bad_input/test_disk_full_keeps_previous_outputs.py``.
"""

from __future__ import annotations

import errno

import pytest
from kedro.framework.project import pipelines

from night_pipeline.atomic import (
    LOCK_FILE,
    SCRATCH,
    AtomicFile,
    remove_stray_temporaries,
    saving_folder,
    swap_in,
)
from night_pipeline.hooks import make_catalog_saves_atomic


def test_every_dataset_conf_base_saves_is_made_atomic(tmp_path, project_catalog):
    catalog = project_catalog(tmp_path / "p", "base")
    outputs = set().union(*(p.all_outputs() for p in pipelines.values()))
    persisted = [n for n in outputs if n in catalog and type(catalog.get(n)).__name__ != "MemoryDataset"]
    assert len(persisted) > 100, "the project's pipelines save their outputs through the catalog"
    assert make_catalog_saves_atomic(catalog, outputs) == []
    # each dataset's class and its bases (SfMMapsDataset is an SfMMapDataset)
    kinds = {
        k.__name__
        for n in persisted
        for k in type(getattr(catalog.get(n), "wrapped", catalog.get(n))).__mro__
    }
    assert {
        "ParquetDataset",
        "JSONDataset",
        "CSVDataset",
        "TextDataset",
        "MatplotlibDataset",
        "SwappingPartitionedDataset",
        "TorchModelDataset",
        "SfMMapDataset",
        "TranslatorsDataset",
    } <= kinds


def test_a_write_error_the_writer_swallowed_still_keeps_the_old_file(tmp_path):
    target = tmp_path / "out.json"
    target.write_text("old")

    class Disk:
        def __init__(self, real):
            self.real = real

        def write(self, data):
            raise OSError(errno.ENOSPC, "No space left on device")

        def __getattr__(self, name):
            return getattr(self.real, name)

    fh = AtomicFile(target, "w")
    fh._file = Disk(fh._file)
    with pytest.raises(OSError, match="No space left"):
        fh.write("new")
    with pytest.raises(OSError, match=r"an earlier write failed.*out\.json"):
        fh.close()  # a writer that caught the error and closed as if all went well
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


def test_atomic_file_refuses_modes_it_cannot_make_atomic(tmp_path):
    for mode in ("ab", "r+", "wb+", "xb"):
        with pytest.raises(ValueError, match="writes a whole file"):
            AtomicFile(tmp_path / "f", mode)


def test_an_overwriting_partitioned_save_still_drops_partitions_that_are_gone(tmp_path):
    from kedro_datasets.partitions import PartitionedDataset

    from night_pipeline.datasets.atomic_saves import make_saves_atomic

    dataset = PartitionedDataset(
        path=str(tmp_path / "masks"), dataset="text.TextDataset", filename_suffix=".txt", overwrite=True
    )
    assert make_saves_atomic(dataset)
    dataset.save({"a": "1", "b": "2"})
    dataset.save({"b": "3", "sub/c": "4"})
    files = {p.relative_to(tmp_path).as_posix(): p.read_text() for p in tmp_path.rglob("*") if p.is_file()}
    assert files == {"masks/b.txt": "3", "masks/sub/c.txt": "4"}


def test_swap_in_replaces_a_folder_and_parks_nothing(tmp_path):
    final = tmp_path / "day_map"
    final.mkdir()
    (final / "old").write_text("old")
    new = saving_folder(final)
    new.mkdir()
    (new / "new").write_text("new")
    swap_in(new, final)
    assert [p.name for p in tmp_path.iterdir()] == ["day_map"] and (final / "new").read_text() == "new"


def test_stray_cleanup_handles_folders_scratch_and_other_data_roots(tmp_path):
    root = tmp_path / "data"
    (root / "06_models" / ".day_map.saving" / "model").mkdir(parents=True)  # killed while filling
    (root / "06_models" / ".translators.old").mkdir()  # killed between renames
    (root / "06_models" / ".translators.old" / "cut.json").write_text("only copy")
    (root / "06_models" / "masks").mkdir()
    (root / "06_models" / ".masks.old").mkdir()  # killed after the swap
    (root / SCRATCH / "night_pipeline_map_x").mkdir(parents=True)
    (root / "08_reporting").mkdir()
    (root / "08_reporting" / ".table.csv.k3j2.tmp").write_text("half")
    (root / "test" / "08_reporting").mkdir(parents=True)  # data/test: conf/test's root
    (root / "test" / LOCK_FILE).write_text("")
    (root / "test" / "08_reporting" / ".x.json.tmp").write_text("a running test run's")
    removed = remove_stray_temporaries(root)
    left = sorted(p.relative_to(root).as_posix() for p in root.rglob("*"))
    assert left == [
        "06_models",
        "06_models/masks",
        "06_models/translators",
        "06_models/translators/cut.json",
        "08_reporting",
        "test",
        f"test/{LOCK_FILE}",
        "test/08_reporting",
        "test/08_reporting/.x.json.tmp",
    ]
    assert len(removed) == 4
