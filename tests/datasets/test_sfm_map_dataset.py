"""SfMMapDataset: a finished map swapped in whole; nothing half-written under its name."""

from __future__ import annotations

import shutil

import pytest
from kedro.io.core import DatasetError

from night_pipeline.datasets.sfm_map_dataset import SfMMapDataset
from night_pipeline.mapping.sfm_map import SfMMap


def _fake_map(folder, marker="one"):
    (folder / "model").mkdir(parents=True)
    (folder / "model" / "points3D.bin").write_text(marker)
    (folder / "map.json").write_text("{}")
    return SfMMap(folder)


def test_save_replaces_the_old_map_and_leaves_no_temporary_folder(tmp_path):
    ds = SfMMapDataset(str(tmp_path / "maps" / "day_map"))
    assert not ds.exists()
    ds.save(_fake_map(tmp_path / "a", "one"))
    ds.save(_fake_map(tmp_path / "b", "two"))
    assert (tmp_path / "maps" / "day_map" / "model" / "points3D.bin").read_text() == "two"
    assert sorted(p.name for p in (tmp_path / "maps").iterdir()) == ["day_map"]
    assert ds.load().path == tmp_path / "maps" / "day_map"


def test_an_unfinished_map_is_refused_and_the_saved_one_kept(tmp_path):
    ds = SfMMapDataset(str(tmp_path / "day_map"))
    ds.save(_fake_map(tmp_path / "a", "one"))
    broken = _fake_map(tmp_path / "b", "two")
    (broken.path / "map.json").unlink()  # a build killed before its last file
    with pytest.raises(DatasetError, match="holds no finished map"):
        ds.save(broken)
    assert (tmp_path / "day_map" / "model" / "points3D.bin").read_text() == "one"
    shutil.rmtree(tmp_path / "day_map")
    with pytest.raises(DatasetError, match="no map under"):
        ds.load()
