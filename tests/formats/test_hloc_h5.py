"""hloc's features.h5 / matches.h5 / pairs-*.txt: round trips, and the layout read back with
plain h5py the way hloc's own readers (``hloc/utils/io.py``, ``match_features.py``) read it."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from night_pipeline.formats.hloc_h5 import (
    feature_names,
    names_to_pair,
    read_features,
    read_matches,
    read_pairs,
    write_features,
    write_matches,
    write_pairs,
)
from night_pipeline.mapping.features import LocalFeatures, to_colmap

RNG = np.random.default_rng(0)
FEATURES = {
    "db/day_1/000001.png": LocalFeatures(
        RNG.uniform(0, 60, (5, 2)).astype(np.float32), RNG.normal(size=(5, 128)).astype(np.float32)
    ),
    "query/night/000002.png": LocalFeatures(
        RNG.uniform(0, 60, (3, 2)).astype(np.float32), RNG.normal(size=(3, 128)).astype(np.float32)
    ),
    "orb.png": LocalFeatures(np.zeros((2, 2), np.float32), RNG.integers(0, 256, (2, 32)).astype(np.uint8)),
}
SIZES = {"db/day_1/000001.png": (64, 48), "query/night/000002.png": (64, 48), "orb.png": (10, 20)}


# hloc's readers, copied from hloc/utils/io.py and parsers.py (the oracle the layout must satisfy)
def hloc_list_h5_names(path):
    names = []
    with h5py.File(str(path), "r", libver="latest") as fd:

        def visit_fn(_, obj):
            if isinstance(obj, h5py.Dataset):
                names.append(obj.parent.name.strip("/"))

        fd.visititems(visit_fn)
    return list(set(names))


def hloc_get_keypoints(path, name):
    with h5py.File(str(path), "r", libver="latest") as hfile:
        dset = hfile[name]["keypoints"]
        return dset.__array__(), dset.attrs.get("uncertainty")


def hloc_get_matches(path, name0, name1):
    def pair_name(a, b):
        return "/".join((a.replace("/", "-"), b.replace("/", "-")))

    with h5py.File(str(path), "r", libver="latest") as hfile:
        pair, reverse = pair_name(name0, name1), False
        if pair not in hfile:
            pair, reverse = pair_name(name1, name0), True
        matches = hfile[pair]["matches0"].__array__()
        scores = hfile[pair]["matching_scores0"].__array__()
    idx = np.where(matches != -1)[0]
    matches = np.stack([idx, matches[idx]], -1)
    if reverse:
        matches = np.flip(matches, -1)
    return matches, scores[idx]


def test_features_round_trip_and_hlocs_layout(tmp_path):
    path = tmp_path / "features.h5"
    write_features(path, FEATURES, SIZES, scores={"orb.png": np.array([0.5, 0.25])})
    assert sorted(hloc_list_h5_names(path)) == sorted(FEATURES) == feature_names(path)
    back = read_features(path)
    for name, feats in FEATURES.items():
        np.testing.assert_array_equal(back[name].points, feats.points)
        np.testing.assert_array_equal(back[name].descriptors, feats.descriptors)
        assert back[name].descriptors.dtype == feats.descriptors.dtype
        # hloc's keypoints are in the project's convention: no shift on the way out, and hloc's
        # own "+= 0.5  # COLMAP origin" on import gives what to_colmap gives
        kps, uncertainty = hloc_get_keypoints(path, name)
        np.testing.assert_array_equal(kps, feats.points)
        np.testing.assert_allclose(kps + 0.5, to_colmap(feats.points), atol=1e-5)
        assert uncertainty == 1.0
    with h5py.File(path, "r") as f:
        group = f["db/day_1/000001.png"]
        assert group["descriptors"].shape == (128, 5)  # hloc's (D, N)
        # match_features.py: torch.empty((1,) + tuple(grp["image_size"])[::-1]) is (1, H, W)
        assert tuple(group["image_size"][()])[::-1] == (48, 64)
        np.testing.assert_array_equal(group["scores"][()], np.zeros(5))
        np.testing.assert_array_equal(f["orb.png"]["scores"][()], [0.5, 0.25])
    assert list(read_features(path, ["orb.png"])) == ["orb.png"]


def test_features_written_by_hloc_in_half_precision_are_read(tmp_path):
    path = tmp_path / "feats-superpoint.h5"
    kps = np.array([[1.25, 2.5], [3.0, 4.75]], np.float16)
    desc = np.array([[0.5, -0.25], [0.125, 1.0], [0.0, 2.0]], np.float16)  # (D=3, N=2)
    with h5py.File(path, "w") as f:  # as extract_features.py with as_half=True
        grp = f.create_group("query/night/IMG_1.jpg")
        for k, v in {
            "keypoints": kps,
            "descriptors": desc,
            "scores": np.ones(2, np.float16),
            "image_size": np.array([640, 480]),
        }.items():
            grp.create_dataset(k, data=v)
    feats = read_features(path)["query/night/IMG_1.jpg"]
    assert feats.points.dtype == np.float32 and feats.descriptors.dtype == np.float32
    np.testing.assert_array_equal(feats.points, [[1.25, 2.5], [3.0, 4.75]])
    np.testing.assert_array_equal(feats.descriptors, [[0.5, 0.125, 0.0], [-0.25, 1.0, 2.0]])


def test_matches_as_hloc_reads_them(tmp_path):
    path = tmp_path / "matches.h5"
    q, d = "query/night/000002.png", "db/day_1/000001.png"
    m = np.array([[0, 4], [2, 1]])
    n = {q: 3, d: 5}
    write_matches(path, {(q, d): m}, n, scores={(q, d): np.array([0.75, 0.5])})
    assert names_to_pair(q, d) == "query-night-000002.png/db-day_1-000001.png"
    with h5py.File(path, "r") as f:
        np.testing.assert_array_equal(f[names_to_pair(q, d)]["matches0"][()], [4, -1, 1])
    for a, b, expected in ((q, d, m), (d, q, m[:, ::-1])):  # either order, as hloc's find_pair
        hloc_m, hloc_s = hloc_get_matches(path, a, b)
        ours, scores = read_matches(path, a, b)
        np.testing.assert_array_equal(hloc_m, expected)
        np.testing.assert_array_equal(ours, expected)
        np.testing.assert_array_equal(scores, [0.75, 0.5])
        np.testing.assert_array_equal(hloc_s, [0.75, 0.5])
    with pytest.raises(ValueError, match=r"no pair \(a, b\) in either order"):
        read_matches(path, "a", "b")


def test_pairs_round_trip(tmp_path):
    pairs = [("query/night/1.png", "db/3.png"), ("query/night/1.png", "db/4.png")]
    write_pairs(tmp_path / "pairs-query-hog5.txt", pairs)
    assert (
        tmp_path / "pairs-query-hog5.txt"
    ).read_text() == "query/night/1.png db/3.png\nquery/night/1.png db/4.png\n"
    assert read_pairs(tmp_path / "pairs-query-hog5.txt") == pairs
    (tmp_path / "bad.txt").write_text("a b\nc\n")
    with pytest.raises(ValueError, match=r"bad.txt:2: expected 'name0 name1', got 'c'"):
        read_pairs(tmp_path / "bad.txt")


def test_bad_features_and_matches_are_named_and_leave_no_file(tmp_path):
    path = tmp_path / "out.h5"
    with pytest.raises(ValueError, match=r"no image size for \['orb.png'\]"):
        write_features(path, FEATURES, {k: v for k, v in SIZES.items() if k != "orb.png"})
    short = {"x.png": LocalFeatures(np.zeros((2, 2), np.float32), np.zeros((3, 128), np.float32))}
    with pytest.raises(ValueError, match="x.png has 2 keypoints, 3 descriptors and 2 scores"):
        write_features(path, short, {"x.png": (4, 4)})
    n = {"a": 2, "b": 3}
    with pytest.raises(ValueError, match=r"pair \(a, b\): an index outside the 2 and 3 keypoints"):
        write_matches(path, {("a", "b"): np.array([[0, 3]])}, n)
    with pytest.raises(ValueError, match="a keypoint of a is matched twice"):
        write_matches(path, {("a", "b"): np.array([[1, 0], [1, 2]])}, n)
    assert list(tmp_path.iterdir()) == []
    with h5py.File(path, "w") as f:
        f.create_group("k.png").create_dataset("keypoints", data=np.zeros((2, 2)))
        f["k.png"].create_dataset("descriptors", data=np.zeros((2, 128)))  # (N, D): not hloc's
    with pytest.raises(ValueError, match=r"'k.png' has 2 keypoints and descriptors of shape \(2, 128\)"):
        read_features(path)
    with pytest.raises(ValueError, match="no keypoints for image 'nope.png'"):
        read_features(path, ["nope.png"])
