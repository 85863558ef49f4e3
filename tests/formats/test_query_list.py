"""Query lists with intrinsics: any COLMAP model, read and written, bad rows named by line."""

from __future__ import annotations

import pytest

from night_pipeline.formats.query_list import read_query_list, write_query_list

AACHEN_ROWS = (
    "# name model w h params\n"
    "query/night/nexus5x/IMG_20161227_173116.jpg SIMPLE_RADIAL 1600 1200 1469.2 800 600 -0.0353\n"
    "\n"
    "query/day/milestone/2010-10-30_17-47-25_73.jpg PINHOLE 1024 768 868.99 866.06 525.94 420.04\n"
)


def test_query_list_reads_models_with_named_parameters(tmp_path):
    path = tmp_path / "night_time_queries_with_intrinsics.txt"
    path.write_text(AACHEN_ROWS)
    queries = read_query_list(path)
    assert list(queries) == [
        "query/night/nexus5x/IMG_20161227_173116.jpg",
        "query/day/milestone/2010-10-30_17-47-25_73.jpg",
    ]
    assert queries["query/night/nexus5x/IMG_20161227_173116.jpg"] == {
        "model": "SIMPLE_RADIAL",
        "width": 1600,
        "height": 1200,
        "f": 1469.2,
        "cx": 800.0,
        "cy": 600.0,
        "k": -0.0353,
    }
    assert queries["query/day/milestone/2010-10-30_17-47-25_73.jpg"]["fy"] == 866.06


def test_query_list_round_trip(tmp_path):
    queries = {
        "a/1.png": {
            "model": "OPENCV",
            "width": 64,
            "height": 48,
            "fx": 50.1,
            "fy": 50.2,
            "cx": 32.0,
            "cy": 24.0,
            "k1": 0.1,
            "k2": 1e-17,
            "p1": -0.3,
            "p2": 0.4,
        },
        "b/2.png": {
            "model": "RADIAL",
            "width": 32,
            "height": 32,
            "f": 1 / 3,
            "cx": 16.0,
            "cy": 16.0,
            "k1": 0.0,
            "k2": 2.0,
        },
    }
    write_query_list(tmp_path / "q.txt", queries)
    assert (tmp_path / "q.txt").read_text().splitlines()[
        1
    ] == "b/2.png RADIAL 32 32 0.3333333333333333 16.0 16.0 0.0 2.0"
    assert read_query_list(tmp_path / "q.txt") == queries


@pytest.mark.parametrize(
    ("row", "message"),
    [
        ("a.jpg SIMPLE_RADIAL 10 10", r"q.txt:2: SIMPLE_RADIAL takes 4 parameters \(f, cx, cy, k\), got 0"),
        ("a.jpg PINHOLE 10 10 1 1 5", r"q.txt:2: PINHOLE takes 4 parameters"),
        ("a.jpg PINHOLE 10 10 1 1 5 5 0.1", r"q.txt:2: PINHOLE takes 4 parameters \(fx, fy, cx, cy\), got 5"),
        ("a.jpg FANCY 10 10 1 1 5 5", r"q.txt:2: unknown COLMAP camera model 'FANCY'"),
        ("a.jpg PINHOLE 10.5 10 1 1 5 5", r"q.txt:2: width and height must be positive integers"),
        ("a.jpg PINHOLE 0 10 1 1 5 5", r"q.txt:2: width and height must be positive integers"),
        ("a.jpg PINHOLE 10 10 1 1 five 5", r"q.txt:2: could not convert string to float: 'five'"),
        ("a.jpg PINHOLE 10 10 1 nan 5 5", r"q.txt:2: parameters must be finite"),
        ("a.jpg", r"q.txt:2: expected 'name MODEL width height params...'"),
        ("b.jpg PINHOLE 10 10 1 1 5 5", r"q.txt:2: 'b.jpg' already given on line 1"),
    ],
)
def test_bad_rows_are_named_by_file_and_line(tmp_path, row, message):
    path = tmp_path / "q.txt"
    path.write_text(f"b.jpg PINHOLE 10 10 1 1 5 5\n{row}\n")
    with pytest.raises(ValueError, match=message):
        read_query_list(path)


def test_unwritable_entries_are_named(tmp_path):
    with pytest.raises(ValueError, match=r"q.txt: the image name 'a b.png' is empty or holds whitespace"):
        write_query_list(tmp_path / "q.txt", {"a b.png": {"model": "PINHOLE"}})
    with pytest.raises(ValueError, match=r"q.txt: x.png: a PINHOLE camera needs \['cy'\]"):
        write_query_list(
            tmp_path / "q.txt",
            {"x.png": {"model": "PINHOLE", "width": 4, "height": 4, "fx": 1, "fy": 1, "cx": 2}},
        )
    assert not (tmp_path / "q.txt").exists()
