"""The real-data tests' gate (tests.support.require_realdata): absent samples skip a developer's
run but fail CI's, so a CI without ../shared/realdata cannot pass by running none of them."""

from __future__ import annotations

from pathlib import Path

import pytest
from tests.support import REALDATA, require_realdata


def test_missing_samples_fail_under_ci_and_name_the_folder(tmp_path, monkeypatch):
    missing = tmp_path / "robotcar_sample"
    for value in ("true", "True", "1"):
        monkeypatch.setenv("CI", value)
        with pytest.raises(
            pytest.fail.Exception, match=r"CI=true and the shared real data is missing: .*robotcar_sample"
        ):
            require_realdata(tmp_path, missing)


def test_missing_samples_skip_outside_ci(tmp_path, monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="shared real data absent"):
        require_realdata(tmp_path / "aachen_sample")
    monkeypatch.setenv("CI", "false")
    with pytest.raises(pytest.skip.Exception):
        require_realdata(tmp_path / "aachen_sample")


def test_present_samples_pass_the_gate_under_ci(tmp_path, monkeypatch):
    monkeypatch.setenv("CI", "true")
    assert require_realdata(tmp_path) is None


def test_the_gate_looks_beside_the_clone():
    clone = Path(__file__).resolve().parents[1]
    assert REALDATA == clone.parent / "shared" / "realdata"
