"""Metadata values read otherwise than written (a latitude of "abc" or 999, a heading of 720)
are named in the ingestion report with their file, row and value."""

import pytest
from tests.support import ingest, ingestion_params, raw_layout


def test_coercions_are_reported_with_the_row(tmp_path):
    traversals, tables = raw_layout(tmp_path, n=4)
    t0 = tables["t0"].astype({"latitude": object})
    t0.loc[1, "latitude"] = "abc"
    t0.loc[2, "latitude"] = 999.0
    t0.loc[3, "heading_deg"] = 720.0
    tables["t0"] = t0
    tables["t1"].loc[0, "heading_deg"] = -90.0
    index, report = ingest(traversals, tables, ingestion_params(tmp_path))
    notes = {(n["traversal"], n["row"], n["column"]): (n["value"], n["action"]) for n in report["coercions"]}
    assert notes == {
        ("t0", 3, "latitude"): ("abc", "not a number: read as missing"),
        ("t0", 4, "latitude"): ("999.0", "outside [-90, 90]: GPS marked invalid"),
        ("t0", 5, "heading_deg"): ("720.0", "wrapped to 0"),
        ("t1", 2, "heading_deg"): ("-90.0", "wrapped to 270"),
    }
    assert all(n["file"].endswith("metadata.csv") for n in report["coercions"])
    assert (
        report["traversals"]["t0"]["coerced_values"] == 3
        and report["traversals"]["t1"]["coerced_values"] == 1
    )
    rows = index.set_index("frame_id")
    assert not rows.loc["t0_001", "gps_valid"] and not rows.loc["t0_002", "gps_valid"]
    assert rows.loc["t0_003", "heading_deg"] == 0.0 and rows.loc["t1_000", "heading_deg"] == pytest.approx(
        270.0
    )
