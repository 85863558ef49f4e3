"""The libraries a run computed with: recorded beside its timings, earlier ones kept while their
outputs stand, a warning when a run leaves outputs of other libraries standing."""

from __future__ import annotations

import json
import logging
import platform

import numpy as np

from night_pipeline import environment
from night_pipeline.environment import differences, library_versions, record_run
from night_pipeline.hooks import write_environment

CV50 = {"numpy": "2.4.6", "opencv-python": "5.0.0.93", "cv2 imported": "5.0.0"}
CV51 = {"numpy": "2.4.6", "opencv-python": "5.1.0.95", "cv2 imported": "5.1.0"}
TORCH = {**CV51, "torch": "2.15.0"}


def test_the_versions_are_the_installed_ones_and_the_imported_cv2s():
    import cv2

    got = library_versions(("numpy", "no-such-distribution-here"))
    assert got["numpy"] == np.__version__
    assert got["no-such-distribution-here"] is None
    assert got["cv2 imported"] == cv2.__version__
    assert got["python"] == platform.python_version() and got["machine"] == platform.machine()
    assert set(library_versions()) == {*environment.DISTRIBUTIONS, "python", "machine", "cv2 imported"}


def test_differences_name_each_library_both_ways():
    assert differences(CV50, CV51) == {
        "cv2 imported": ("5.0.0", "5.1.0"), "opencv-python": ("5.0.0.93", "5.1.0.95")
    }  # fmt: skip
    assert differences(CV51, TORCH) == {"torch": (None, "2.15.0")}
    assert differences(CV51, dict(CV51)) == {}


def test_a_record_keeps_earlier_libraries_while_their_outputs_stand():
    assert record_run(CV51, 0, False, {"libraries": CV50}) == (None, {})  # a no-op computed nothing
    assert record_run(CV50, 3, False, None) == ({"libraries": CV50}, {})  # the first run
    assert record_run(CV51, 3, False, {"libraries": CV51}) == ({"libraries": CV51}, {})
    partial, changed = record_run(CV51, 3, False, {"libraries": CV50})
    assert partial == {"libraries": CV51, "outputs_also_made_with": [CV50]}
    assert changed == {"cv2 imported": ("5.0.0", "5.1.0"), "opencv-python": ("5.0.0.93", "5.1.0.95")}
    # a third environment: both earlier ones stand, the most recent first; one equal to now drops out
    third, changed = record_run(TORCH, 1, False, partial)
    assert third["outputs_also_made_with"] == [CV51, CV50] and changed == {"torch": (None, "2.15.0")}
    back, _ = record_run(CV50, 1, False, partial)
    assert back["outputs_also_made_with"] == [CV51]
    # a run that remade every node leaves no earlier output standing
    assert record_run(TORCH, 9, True, third) == ({"libraries": TORCH}, {})


def test_the_file_is_written_kept_on_a_no_op_and_warns_on_mixed_outputs(tmp_path, monkeypatch, caplog):
    path = tmp_path / "08_reporting" / "environment.json"
    path.parent.mkdir()
    monkeypatch.setattr(environment, "library_versions", lambda: dict(CV50))
    write_environment(path, nodes_run=5, remade_everything=True)
    assert json.loads(path.read_text()) == {"libraries": CV50}
    first = path.read_bytes()
    monkeypatch.setattr(environment, "library_versions", lambda: dict(CV51))
    write_environment(path, nodes_run=0, remade_everything=False)
    assert path.read_bytes() == first
    with caplog.at_level(logging.WARNING, logger="night_pipeline.hooks"):
        write_environment(path, nodes_run=2, remade_everything=False)
    assert json.loads(path.read_text()) == {"libraries": CV51, "outputs_also_made_with": [CV50]}
    assert "opencv-python 5.0.0.93 -> 5.1.0.95" in caplog.text and "kedro run --full" in caplog.text
    assert [p.name for p in path.parent.iterdir()] == ["environment.json"]  # no temporary left


def test_an_unreadable_record_is_named_and_written_afresh(tmp_path, monkeypatch, caplog):
    path = tmp_path / "environment.json"
    monkeypatch.setattr(environment, "library_versions", lambda: dict(CV51))
    for bad in ("{not json", '["a", "list"]', '{"libraries": "5.0"}'):
        path.write_text(bad)
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="night_pipeline.hooks"):
            write_environment(path, nodes_run=1, remade_everything=False)
        assert str(path) in caplog.text and "written afresh" in caplog.text
        assert json.loads(path.read_text()) == {"libraries": CV51}


def test_the_hook_keeps_earlier_libraries_unless_the_run_remade_every_default_node(tmp_path, monkeypatch):
    """The timings hook's end of run: a run of part of ``__default__`` leaves earlier outputs
    standing, one that ran (or left out) all of it does not."""
    from night_pipeline.hooks import ENVIRONMENT_FILE, RunTimingsHooks

    path = tmp_path / ENVIRONMENT_FILE
    path.parent.mkdir(parents=True)
    monkeypatch.setattr(environment, "library_versions", lambda: dict(CV51))
    hooks = RunTimingsHooks()
    for default_nodes, expected in (({"a", "b"}, {"libraries": CV51, "outputs_also_made_with": [CV50]}),
                                    ({"a"}, {"libraries": CV51})):
        path.write_text(json.dumps({"libraries": CV50}))
        hooks.data_root, hooks.pipeline_nodes, hooks.default_nodes = str(tmp_path), ["a"], default_nodes
        hooks.rows = {"a": {"node": "a", "status": "run", "wall_s": 1.0, "cpu_s": 1.0, "peak_rss_mb": 1.0,
                            "started": ""}}
        hooks._write(failed=False)
        assert json.loads(path.read_text()) == expected
