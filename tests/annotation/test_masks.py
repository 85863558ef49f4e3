"""RLE round trips: masks, polygons and uncompressed counts."""

import numpy as np

from night_pipeline.annotation.masks import (
    box_to_rle,
    decode_rle,
    encode_rle,
    polygons_to_rle,
    rle_area,
    rle_bbox,
)


def test_rle_round_trip_random_masks():
    rng = np.random.default_rng(0)
    for shape in [(1, 1), (7, 13), (64, 48)]:
        mask = (rng.random(shape) > 0.6).astype(np.uint8)
        rle = encode_rle(mask)
        assert isinstance(rle["counts"], str) and rle["size"] == list(shape)
        assert np.array_equal(decode_rle(rle), mask)
        assert decode_rle({"size": rle["size"], "counts": rle["counts"].encode()}).sum() == mask.sum()


def test_polygon_box_area_bbox():
    rle = polygons_to_rle([[2, 2, 6, 2, 6, 6, 2, 6]], 10, 8)
    assert rle_bbox(rle)[:2] == [2.0, 2.0]
    assert 16 <= rle_area(rle) <= 25
    assert rle_area(box_to_rle([1, 1, 3, 2], 10, 8)) == 6
    assert rle_bbox(encode_rle(np.zeros((4, 4), np.uint8))) == [0.0, 0.0, 0.0, 0.0]


def test_uncompressed_counts_decode():
    mask = np.zeros((3, 4), np.uint8)
    mask[1, 1:3] = 1  # column-major runs: 4 zeros, 1 one, 2 zeros, 1 one, 4 zeros
    assert np.array_equal(decode_rle({"size": [3, 4], "counts": [4, 1, 2, 1, 4]}), mask)
