"""Every night frame quarantined under a lenient ``max_bad_fraction``: ingestion completes, but
pairing refuses to 'complete successfully' with zero rows and names why."""

import pytest
from tests.support import ingest, ingestion_params, raw_layout

from night_pipeline.pipelines.pairing.nodes import pair_night_with_day


def test_pairing_without_night_frames_names_the_stage_and_the_report(tmp_path):
    traversals, tables = raw_layout(tmp_path, n=4, conditions=("day", "night"))
    for rel in tables["t1"]["file"]:
        (tmp_path / rel).write_bytes(b"")
    index, report = ingest(traversals, tables, ingestion_params(tmp_path, max_bad_fraction=0.9))
    assert report["traversals"]["t1"]["rejected"] == 4 and report["reasons"] == {"empty_file": 4}
    with pytest.raises(
        ValueError, match=r"pairing: no night frame to pair .*t0 \(day\).: 4.*ingestion report"
    ):
        pair_night_with_day(index, {"raw_root": str(tmp_path)})


def test_no_frame_at_all_is_not_a_fraction(tmp_path):
    traversals, tables = raw_layout(tmp_path, n=3)
    for table in tables.values():
        for rel in table["file"]:
            (tmp_path / rel).unlink()
    with pytest.raises(ValueError, match="all 6 listed frames .* were quarantined"):
        ingest(traversals, tables, ingestion_params(tmp_path, max_bad_fraction=1.0))
