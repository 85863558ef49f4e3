"""A map from photos alone (mapping.sfm_from_images): the similarity's closed form, the pairs, the
synthetic day drive reconstructed and aligned, and the real Aachen sample."""

from __future__ import annotations

import copy
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from tests.support import REALDATA, require_realdata

from night_pipeline.formats.hloc_h5 import read_pairs
from night_pipeline.frames import read_frame
from night_pipeline.geometry import quaternion_to_rotation
from night_pipeline.mapping.features import extract
from night_pipeline.mapping.localize import FAILURE_REASONS, TOO_FEW_MATCHES
from night_pipeline.mapping.sfm_from_images import (
    SFM_DEFAULTS,
    Similarity,
    align,
    image_pairs,
    main,
    reconstruct,
    register_queries,
    umeyama,
)
from night_pipeline.pipelines.synthetic.nodes import (
    build_synthetic_world,
    describe_cameras,
    plan_synthetic_traversals,
    render_synthetic_frames,
    validate_synthetic_parameters,
)

AACHEN = REALDATA / "aachen_sample"
POSE = ["x", "y", "z", "qw", "qx", "qy", "qz"]


def _rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def test_umeyama_recovers_a_known_similarity_exactly():
    rng = np.random.default_rng(0)
    src = rng.normal(size=(12, 3))
    truth = Similarity(2.5, _rotation([1, 2, 3], 0.7), np.array([10.0, -4.0, 1.5]))
    got = umeyama(src, truth.apply(src))
    assert got.scale == pytest.approx(2.5, abs=1e-12)
    assert np.abs(got.rotation - truth.rotation).max() < 1e-12
    assert np.abs(got.translation - truth.translation).max() < 1e-12
    assert np.linalg.det(got.rotation) == pytest.approx(1.0)


def test_umeyama_never_returns_a_reflection_and_refuses_points_on_a_line():
    rng = np.random.default_rng(1)
    src = rng.normal(size=(8, 3))
    mirrored = src * np.array([1.0, 1.0, -1.0])  # no rotation maps these: the best proper one
    assert np.linalg.det(umeyama(src, mirrored).rotation) == pytest.approx(1.0)
    line = np.outer(np.arange(5.0), [1.0, 2.0, 0.5])
    with pytest.raises(ValueError, match="one line"):
        umeyama(line, line)


def test_pairs_exhaustive_sequential_and_by_retrieval():
    names = ["a", "b", "c", "d"]
    assert image_pairs(names, "exhaustive") == [
        ("a", "b"),
        ("a", "c"),
        ("a", "d"),
        ("b", "c"),
        ("b", "d"),
        ("c", "d"),
    ]
    assert image_pairs(names, "sequential", overlap=2) == [
        ("a", "b"),
        ("a", "c"),
        ("b", "c"),
        ("b", "d"),
        ("c", "d"),
    ]
    # a and c look alike, b and d look alike: each one's single nearest is its twin
    desc = np.array([[1.0, 0.0], [0.0, 1.0], [0.9, 0.1], [0.1, 0.9]], np.float32)
    desc /= np.linalg.norm(desc, axis=1, keepdims=True)
    assert image_pairs(names, "retrieval", num=1, descriptors=desc) == [("a", "c"), ("b", "d")]
    with pytest.raises(ValueError, match="method"):
        image_pairs(names, "vocab_tree")


def test_pairs_at_their_defaults_and_boundaries_and_what_they_refuse():
    """Defaults: every pair; each image with its next 5 (sequential) or its 10 nearest (retrieval,
    checked against the cosine ranking worked out here). An overlap or num beyond the set gives
    every pair; below 1, not whole, or descriptors not one per image: refused, naming the setting."""
    names = [f"f{i:02d}" for i in range(12)]
    every = [(a, b) for i, a in enumerate(names) for b in names[i + 1 :]]
    assert image_pairs(names) == every
    assert image_pairs(names, "sequential") == [
        (names[i], names[j]) for i in range(12) for j in range(i + 1, min(12, i + 6))
    ]
    assert image_pairs(names, "sequential", overlap=2.0) == image_pairs(names, "sequential", overlap=2)
    assert image_pairs(names, "sequential", overlap=1) == list(zip(names[:-1], names[1:], strict=True))
    assert (
        image_pairs(names, "sequential", overlap=11) == every == image_pairs(names, "sequential", overlap=40)
    )
    desc = np.random.default_rng(3).normal(size=(12, 6)).astype(np.float32)
    desc /= np.linalg.norm(desc, axis=1, keepdims=True)
    sims = desc @ desc.T
    np.fill_diagonal(sims, -np.inf)

    def nearest(k):
        return sorted({tuple(sorted((i, int(j)))) for i in range(12) for j in np.argsort(-sims[i])[:k]})

    assert image_pairs(names, "retrieval", descriptors=desc) == [(names[i], names[j]) for i, j in nearest(10)]
    assert nearest(10) != nearest(9)
    two = image_pairs(names, "retrieval", num=2, descriptors=desc)
    assert two == [(names[i], names[j]) for i, j in nearest(2)] and len(two) < len(nearest(3))
    assert image_pairs(names, "retrieval", num=11, descriptors=desc) == every
    assert image_pairs(names, "retrieval", num=50, descriptors=desc) == every
    for setting, kwargs in (("overlap", {"overlap": 0}), ("overlap", {"overlap": 2.5})):
        with pytest.raises(
            ValueError, match=rf"^parameter sfm_from_images\.pairs\.{setting} must be an integer >= 1"
        ):
            image_pairs(names, "sequential", **kwargs)
    for bad in (0, 1.5):
        with pytest.raises(
            ValueError, match=r"^parameter sfm_from_images\.pairs\.num must be an integer >= 1"
        ):
            image_pairs(names, "retrieval", num=bad, descriptors=desc)
    for bad in (None, desc[:11]):
        with pytest.raises(
            ValueError, match="^sfm_from_images: retrieval pairs need one global descriptor per image$"
        ):
            image_pairs(names, "retrieval", descriptors=bad)
    with pytest.raises(
        ValueError,
        match=r"^parameter sfm_from_images\.pairs\.method must be one of "
        r"\['exhaustive', 'sequential', 'retrieval'\], got 'vocab_tree'$",
    ):
        image_pairs(names, "vocab_tree")


@pytest.fixture(scope="module")
def day_drive(tmp_path_factory, test_parameters):
    """A short stretch of the synthetic day traversal (20 frames about 1 m apart), rendered at
    320 x 256 px."""
    params = copy.deepcopy(test_parameters["synthetic"])
    params["raw_root"] = str(tmp_path_factory.mktemp("sfm_drive") / "raw")
    params["image"].update(width=320, height=256)
    params["world"].update(route_length_m=20.0, texture_px_per_m=32.0)
    day, night = params["traversals"][0], params["traversals"][2]  # the validation wants a night
    params["traversals"] = [dict(day, speed_mps=10.0), dict(night, speed_mps=10.0)]
    spec = validate_synthetic_parameters(params)
    world = build_synthetic_world(spec)
    _, metadata, _, _ = render_synthetic_frames(spec, world, plan_synthetic_traversals(spec, world))
    return Path(params["raw_root"]), metadata["day_1"], describe_cameras(params)["cam0"]


@pytest.fixture(scope="module")
def day_sfm(day_drive, tmp_path_factory):
    root, table, _ = day_drive
    truth = {r.file: (r.x, r.y, r.z) for r in table.itertuples()}
    out = tmp_path_factory.mktemp("sfm_day") / "map"
    # the camera unknown: COLMAP's prior focal length, refined; every pair matched (sequential
    # pairs of the next 5 frames break the model at the stretch's turn: 5.0 m median error)
    started = time.perf_counter()
    stats = reconstruct(
        root,
        out,
        list(table["file"]),
        positions=truth,
        features="sift_dark",
        pairs={"method": "exhaustive"},
        name="day_1",
    )
    wall = time.perf_counter() - started
    return out, {**stats, "wall_around_the_call": wall}, truth


def test_the_synthetic_day_drive_registers_from_its_images_alone(day_sfm, day_drive):
    out, stats, truth = day_sfm
    _, table, camera = day_drive
    assert stats["images"] == len(table) == 20
    assert stats["registered_frames"] == 20 and stats["unregistered"] == []
    assert 0 < stats["pairs_verified"] <= stats["pairs"] == 190  # every pair of 20 matched
    assert stats["name"] == "day_1" and stats["features"] == "sift_dark"
    assert 0 < stats["seconds"] <= stats["wall_around_the_call"] + 0.01  # its own time, not a clock
    # similarity-aligned to the true centres: measured 0.031 m median, 0.077 m at most
    assert stats["aligned_to"] == 20
    assert stats["aligned_median_error_m"] < 0.5
    assert stats["aligned_max_error_m"] < 0.5
    info = json.loads((out / "map.json").read_text())
    assert info["scale_free"] is False and info["source"] == "sfm_from_images"
    assert (
        sorted(info["alignment"]) == ["rotation", "scale", "translation"] and info["alignment"]["scale"] > 0
    )
    rotation = np.array(info["alignment"]["rotation"])
    assert np.abs(rotation @ rotation.T - np.eye(3)).max() < 1e-9
    assert info["features_name"] == "sift_dark" and info["matcher"] == SFM_DEFAULTS["matcher"]
    assert info["pairs"] == {**SFM_DEFAULTS["pairs"], "method": "exhaustive"}
    # the pairs matched, by the map's names (here the images' own: no frame_ids given)
    assert read_pairs(out / "pairs.txt") == image_pairs(sorted(table["file"]), "exhaustive")
    # the refined focal length lands near the renderer's (277.1 px)
    assert info["camera"]["model"] == "SIMPLE_RADIAL"
    assert info["camera"]["f"] == pytest.approx(camera["fx"], rel=0.1)
    # the map folder's pose table holds the aligned cameras: centres at the truth, axes too
    frames = pd.read_parquet(out / "frames.parquet").set_index("frame_id")
    rows = table.set_index("file")
    for name in frames.index:
        assert np.linalg.norm(frames.loc[name, ["x", "y", "z"]].to_numpy(float) - truth[name]) < 0.5
        R = quaternion_to_rotation(frames.loc[name, ["qw", "qx", "qy", "qz"]].to_numpy(float))
        R_true = quaternion_to_rotation(rows.loc[name, ["qw", "qx", "qy", "qz"]].to_numpy(float))
        angle = np.degrees(np.arccos(np.clip((np.trace(R.T @ R_true) - 1) / 2, -1, 1)))
        # measured 2.8-3.1 degrees, nearly all of it a roll about the drive's direction: centres
        # close to one line (and one height) hold the rotation about that line only weakly
        assert angle < 5.0
    assert (out / "model" / "images.bin").is_file() and (out / "database.db").is_file()
    assert len(np.load(out / "retrieval.npy")) == len(frames)


def test_without_positions_the_map_is_scale_free(day_drive, day_sfm, tmp_path, caplog):
    """Also rebuilt in place: written over a copy of the 20-frame map, the folder holds the new
    map of 8 frames, whose features load back as they were extracted (not the old map's). Its
    frame ids hold a space, which hloc's pairs file cannot: no pairs.txt, not even the old map's."""
    import shutil

    from night_pipeline.mapping.sfm_map import SfMMap

    root, table, camera = day_drive
    names = list(table["file"])[10:18]  # their features files take the names of frames 0-7's
    ids = {n: f"frame {i}" for i, n in enumerate(names)}
    shutil.copytree(day_sfm[0], tmp_path / "map")
    stats = reconstruct(
        root,
        tmp_path / "map",
        names,
        frame_ids=ids,
        features="sift_dark",
        camera=camera,
        pairs={"method": "exhaustive"},
        mapper={"min_model_size": 3},
        min_registered=8,  # every one of the 8: as many as asked for is enough
    )
    info = json.loads((tmp_path / "map" / "map.json").read_text())
    assert stats["registered_frames"] == 8
    assert "aligned_median_error_m" not in stats
    assert info["scale_free"] is True and info["alignment"] is None
    # a camera given is kept as given (not refined)
    assert info["camera"] == {
        k: (float(v) if k not in ("model", "width", "height") else v) for k, v in camera.items()
    }
    rebuilt = SfMMap(tmp_path / "map")
    assert sorted(rebuilt.frames["frame_id"]) == sorted(ids.values())
    assert not (tmp_path / "map" / "pairs.txt").exists() and "pairs.txt is not written" in caplog.text
    assert stats["mean_keypoints"] == rebuilt.frames["keypoints"].mean()  # all 8 registered
    assert rebuilt.reconstruction.num_reg_images() == 8
    old = pd.read_parquet(day_sfm[0] / "frames.parquet").set_index("features_file")["keypoints"]
    path = {i: n for n, i in ids.items()}
    for row in rebuilt.frames.itertuples():
        image = read_frame(root / path[row.frame_id])
        assert len(rebuilt.features(row.frame_id)) == row.keypoints == len(extract(image, "sift_dark"))
    new = rebuilt.frames.set_index("features_file")["keypoints"]
    assert (new != old.loc[new.index]).any()


def test_align_by_ransac_ignores_a_wild_fix(day_sfm):
    import pycolmap

    out, _, truth = day_sfm
    rec = pycolmap.Reconstruction(str(out / "model"))  # already aligned: the identity is the answer
    fixes = dict(truth)
    wild = sorted(fixes)[3]
    fixes[wild] = np.asarray(fixes[wild]) + [40.0, -30.0, 5.0]
    robust = align(rec, fixes, max_error_m=1.0)
    assert robust.scale == pytest.approx(1.0, abs=0.01)
    assert np.abs(robust.translation).max() < 0.2
    plain = align(rec, fixes)  # least squares is pulled by the wild fix
    assert np.abs(plain.translation).max() > 1.0
    assert align(rec, {wild: fixes[wild]}) is None  # fewer than three positions


def test_too_few_registered_images_names_the_set(day_drive, tmp_path):
    root, table, _ = day_drive
    with pytest.raises(ValueError, match=r"day_1: 0 of 2 images registered"):
        # two frames far apart along the drive: no pair survives verification
        reconstruct(
            root,
            tmp_path / "map",
            [table["file"].iloc[0], table["file"].iloc[-1]],
            features="sift_dark",
            name="day_1",
            min_registered=2,
        )


def test_align_needs_three_known_cameras_and_no_more(day_sfm):
    import pycolmap

    from night_pipeline.mapping.sfm_from_images import _image_id

    out, _, truth = day_sfm
    rec = pycolmap.Reconstruction(str(out / "model"))  # already aligned: the identity is the answer
    names = sorted(truth)
    three = {n: truth[n] for n in (names[0], names[10], names[19])}
    for max_error_m in (None, 1.0):  # least squares and RANSAC both start at three cameras
        sim = align(rec, three, max_error_m=max_error_m)
        assert sim is not None, max_error_m
        assert sim.scale == pytest.approx(1.0, abs=0.05)
        assert np.abs(sim.translation).max() < 0.5
    assert align(rec, dict(list(three.items())[:2])) is None
    with pytest.raises(KeyError, match="no_such_frame"):
        _image_id(rec, "no_such_frame.png")


def test_the_command_line_maps_photos_and_registers_a_held_out_one_where_it_was(
    day_drive, tmp_path, monkeypatch
):
    """Nine frames of the day drive as a folder of photos: the command line maps eight with the
    camera given and registers the fifth, held out, in a camera of its own (COLMAP's prior focal
    length, refined). The map is scale-free, so the known answer goes through the truth: carried
    onto the true centres by the eight map cameras (a similarity), the held-out camera lands at
    its own true centre, and its refined focal length near the renderer's."""
    import shutil

    from night_pipeline.mapping.localize import TOO_FEW_INLIERS

    root, table, camera = day_drive
    photos = tmp_path / "photos"
    photos.mkdir()
    files = list(table["file"])[:9]
    for file in files:
        shutil.copyfile(root / file, photos / Path(file).name)
    (photos / "notes.txt").write_text("not a photo")
    names = [Path(f).name for f in files]
    held_out = names[4]
    table_true = table.iloc[:9].assign(name=names)
    given = " ".join(str(camera[k]) for k in ("model", "width", "height", "fx", "fy", "cx", "cy"))
    out = tmp_path / "map"
    argv = [str(photos), str(out), "--features", "sift_dark", "--camera", given, "--queries", held_out]
    assert main(argv) == 0
    info = json.loads((out / "map.json").read_text())
    assert info["statistics"]["registered_frames"] == 8 and info["scale_free"] is True
    assert info["camera"]["fx"] == camera["fx"]  # the camera given is kept for the map
    frames = pd.read_parquet(out / "frames.parquet").set_index("frame_id")
    assert sorted(frames.index) == sorted(set(names) - {held_out})
    table = pd.read_csv(out / "queries.csv")
    assert table["name"].tolist() == [held_out]
    query = table.iloc[0]
    assert query["status"] == "registered", query.to_dict()
    # carried onto the truth by the eight map cameras, the held-out camera lands at its own
    truth = table_true.set_index("name")[["x", "y", "z"]]
    to_truth = umeyama(frames[["x", "y", "z"]].to_numpy(float), truth.loc[frames.index].to_numpy(float))
    centre = query[["x", "y", "z"]].to_numpy(float)
    error_m = np.linalg.norm(to_truth.apply(centre) - truth.loc[held_out].to_numpy(float))
    assert error_m < 0.25, error_m
    assert query["focal_px"] == pytest.approx(camera["fx"], rel=0.1)  # from a 384 px prior

    # its own camera given: kept (not refined); the k most similar map images only; the pose's
    # thresholds refuse it with their reasons
    query_path = {held_out: photos / held_out}
    fixed = register_queries(out, query_path, cameras={held_out: camera}, k=2)
    assert fixed.loc[0, "status"] == "registered"
    assert fixed.loc[0, "focal_px"] == camera["fx"]
    fixed_error_m = np.linalg.norm(
        to_truth.apply(fixed.loc[0, ["x", "y", "z"]].to_numpy(float)) - truth.loc[held_out].to_numpy(float)
    )
    assert fixed_error_m < 0.25, fixed_error_m
    everything = register_queries(out, query_path, cameras={held_out: camera})
    assert 0 < fixed.loc[0, "matches_2d3d"] < everything.loc[0, "matches_2d3d"]  # two map images of eight
    refused = register_queries(out, query_path, cameras={held_out: camera}, pose={"min_inliers": 100_000})
    row = refused.iloc[0]
    assert row["status"] == "refused" and row["reason"] == TOO_FEW_INLIERS
    assert row["inliers"] == everything.loc[0, "inliers"] > 0 and np.isnan(row["x"])
    refused = register_queries(out, query_path, pose={"min_matches": 100_000})
    assert refused.loc[0, "reason"] == TOO_FEW_MATCHES and refused.loc[0, "inliers"] == 0
    columns = ["name", "status", "reason", "matches_2d3d", "inliers", *POSE, "focal_px"]
    assert list(fixed.columns) == list(refused.columns) == columns
    assert fixed.loc[0, "reason"] == "" and np.isnan(refused.loc[0, "focal_px"])

    # each threshold at its boundary (as many as asked for is enough), and the matcher's and
    # RANSAC's settings reach them
    def register(**options):
        return register_queries(out, query_path, cameras={held_out: camera}, **options).iloc[0]

    matches, inliers = everything.loc[0, "matches_2d3d"], everything.loc[0, "inliers"]
    assert register(pose={"min_matches": matches})["status"] == "registered"
    assert register(pose={"min_matches": matches + 1})["reason"] == TOO_FEW_MATCHES
    assert register(pose={"min_inliers": inliers})["status"] == "registered"
    assert register(pose={"min_inliers": inliers + 1})["reason"] == TOO_FEW_INLIERS
    assert 0 < register(match={"ratio": 0.6})["matches_2d3d"] < matches
    assert register(pose={"max_error_px": 0.5})["inliers"] < inliers
    with pytest.raises(ValueError, match=r"\['kk'\] for sfm_from_images\.register;"):
        register(kk=2)
    with pytest.raises(ValueError, match=r"\['min_match'\] for sfm_from_images\.register\.pose;"):
        register(pose={"min_match": 2})
    half_a_camera = {"model": "PINHOLE", "width": 320, "height": 256, "fx": 277.0}
    with pytest.raises(ValueError, match=rf"query {held_out}: a PINHOLE camera needs"):
        register_queries(out, query_path, cameras={held_out: half_a_camera})

    # the query's global descriptor is computed with the map's own retrieval settings
    import night_pipeline.mapping.sfm_from_images as sfm_module

    settings = {"cells": 8, "orientations": 9, "size": [128, 96]}  # the defaults, written out
    info["retrieval"] = settings
    (out / "map.json").write_text(json.dumps(info))
    seen, real = [], sfm_module.global_descriptor
    spy = lambda image, **kw: seen.append(kw) or real(image, **kw)  # noqa: E731
    monkeypatch.setattr(sfm_module, "global_descriptor", spy)
    assert register(k=2)["status"] == "registered" and seen == [settings]

    # a blank photo is refused (no features) and the queries after it are still registered; a
    # PnP that finds no pose is refused with that reason
    import cv2
    import pycolmap

    from night_pipeline.mapping.localize import NO_POSE

    cv2.imwrite(str(tmp_path / "blank.png"), np.full((256, 320, 3), 90, np.uint8))
    blank_first = {"blank.png": tmp_path / "blank.png", **query_path}
    two = register_queries(out, blank_first, cameras={held_out: camera})
    assert two["name"].tolist() == ["blank.png", held_out]
    assert two["reason"].tolist() == [TOO_FEW_MATCHES, ""] and two.loc[1, "status"] == "registered"
    monkeypatch.setattr(pycolmap, "estimate_and_refine_absolute_pose", lambda *args: None)
    row = register()
    assert row["status"] == "refused" and row["reason"] == NO_POSE and row["inliers"] == 0


def test_the_command_line_passes_its_defaults_and_options_on(tmp_path, monkeypatch, capsys):
    """What ``main`` hands the reconstruction and the registration (spies in their place): every
    photo under the folder but the queries, and each option or its default."""
    import night_pipeline.mapping.sfm_from_images as sfm

    calls = {}

    def reconstruct_spy(images, out, names, **conf):
        calls.update(images=images, out=out, names=names, **conf)
        return {"images": len(names)}

    def register_spy(out, queries):
        calls["queries"] = queries
        return pd.DataFrame({"name": sorted(queries), "status": "registered"})

    monkeypatch.setattr(sfm, "reconstruct", reconstruct_spy)
    monkeypatch.setattr(sfm, "register_queries", register_spy)
    photos, out = tmp_path / "photos", tmp_path / "map"
    (photos / "sub").mkdir(parents=True)
    for name in ("a.png", "b.jpg", "sub/c.png"):
        (photos / name).write_bytes(b"")
    assert sfm.main([str(photos), str(out)]) == 0
    assert calls == {
        "images": photos,
        "out": out,
        "names": ["a.png", "b.jpg", "sub/c.png"],
        "features": "sift_hloc",
        "pairs": {"method": "exhaustive", "overlap": 5, "num": 10},
        "camera": None,
        "mapper": {"min_model_size": 3},
        "name": str(photos),
    }
    assert json.loads(capsys.readouterr().out) == {"images": 3}

    calls.clear()
    out.mkdir()
    options = ["--features", "orb", "--pairs", "sequential", "--overlap", "2", "--num", "4"]
    options += ["--min-model-size", "2", "--camera", "PINHOLE 32 24 30 30 16 12", "--queries", "sub/c.png"]
    assert sfm.main([str(photos), str(out), *options]) == 0
    assert calls["names"] == ["a.png", "b.jpg"] and calls["features"] == "orb"
    assert calls["pairs"] == {"method": "sequential", "overlap": 2, "num": 4}
    assert calls["mapper"] == {"min_model_size": 2} and calls["camera"]["fx"] == 30.0
    assert calls["queries"] == {"sub/c.png": photos / "sub" / "c.png"}
    assert (out / "queries.csv").read_text().splitlines() == ["name,status", "sub/c.png,registered"]
    with pytest.raises(SystemExit):
        sfm.main([str(photos), str(out), "--pairs", "vocab_tree"])
    assert "invalid choice: 'vocab_tree'" in capsys.readouterr().err


def test_the_aachen_sample_shop_front_and_its_night_frame(tmp_path, capsys):
    """Three day frames of one shop front reconstructed from the photos alone; the night frame
    registered against them (ALIKED + LightGlue: measured 195 2-D–3-D matches, 105 inliers) or
    refused with its reason (SIFT: 5 matches, too few)."""
    require_realdata(AACHEN)
    out = tmp_path / "aachen"
    assert main([str(AACHEN), str(out), "--features", "aliked_lightglue", "--queries", "query.jpg"]) == 0
    info = json.loads((out / "map.json").read_text())
    assert info["statistics"]["registered_frames"] == 3 and info["scale_free"] is True
    assert info["statistics"]["points3D"] >= 100
    table = pd.read_csv(out / "queries.csv")
    night = table.set_index("name").loc["query.jpg"]
    assert night["status"] == "registered", night.to_dict()
    assert night["inliers"] >= 50
    assert 500 < night["focal_px"] < 3000  # refined from the 1920 px prior

    refused = register_queries(out, {"query.jpg": AACHEN / "query.jpg"}, pose={"min_matches": 400})
    assert refused.loc[0, "status"] == "refused" and refused.loc[0, "reason"] == TOO_FEW_MATCHES
    assert set(refused["reason"]) <= set(FAILURE_REASONS)


def test_frame_positions_take_poses_else_gps_fixes_in_metres():
    from night_pipeline.geometry import EARTH_RADIUS_M
    from night_pipeline.mapping.sfm_from_images import frame_positions

    frames = pd.DataFrame(
        {
            "path": ["a.png", "b.png", "c.png", "d.png"],
            "x": [0.0, 1.0, 2.0, 3.0], "y": 0.0, "z": 1.5,
            "qw": 1.0, "qx": 0.0, "qy": 0.0, "qz": 0.0,
            "latitude": [44.0, 44.0, 44.0 + 1e-5, np.nan], "longitude": [-96.0, -96.0 + 1e-5, -96.0, np.nan],
            "altitude": 500.0, "gps_valid": [True, True, True, False],
        }
    )  # fmt: skip
    positions, source = frame_positions(frames)
    assert source == "poses" and np.allclose(positions["c.png"], [2.0, 0.0, 1.5])
    no_poses = frames.assign(x=np.nan)
    positions, source = frame_positions(no_poses)
    assert source == "gps" and sorted(positions) == ["a.png", "b.png", "c.png"]  # d has no valid fix
    # c is 1e-5 degrees north of a: 1.11 m; b 1e-5 degrees east of it: 1.11 m times cos(latitude)
    north = np.radians(1e-5) * EARTH_RADIUS_M
    assert positions["c.png"][1] - positions["a.png"][1] == pytest.approx(north, rel=1e-6)
    east = positions["b.png"][0] - positions["a.png"][0]
    assert east == pytest.approx(north * np.cos(np.radians(44.0)), rel=1e-4)
    assert frame_positions(no_poses.assign(gps_valid=False)) == ({}, "none")


def test_umeyama_needs_three_pairs_and_recovers_the_similarity_from_exactly_three():
    truth = Similarity(0.5, _rotation([0, 0, 1], 1.2), np.array([3.0, 2.0, -1.0]))
    src = np.array([[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [0.0, 3.0, 1.0]])
    got = umeyama(src, truth.apply(src))  # three points off one line: the fewest it accepts
    assert got.scale == pytest.approx(0.5, abs=1e-12)
    assert np.abs(got.rotation - truth.rotation).max() < 1e-12
    assert np.abs(got.translation - truth.translation).max() < 1e-12
    with pytest.raises(ValueError, match=r"^umeyama: needs >= 3 point pairs, got 2 and 2 points$"):
        umeyama(src[:2], src[:2])
    with pytest.raises(ValueError, match=r"^umeyama: needs >= 3 point pairs, got 4 and 3 points$"):
        umeyama(np.vstack([src, [[1.0, 1.0, 1.0]]]), src)


def test_the_similarity_in_map_json_is_plain_floats_by_name():
    """``map.json``'s ``alignment`` block: scale, rotation and translation as JSON floats, whatever
    array types the similarity holds."""
    sim = Similarity(2, np.eye(3, dtype=int), np.array([1, -2, 3]))
    got = json.loads(json.dumps(sim.to_dict()))
    assert got == {"scale": 2.0, "rotation": np.eye(3).tolist(), "translation": [1.0, -2.0, 3.0]}
    values = [got["scale"], *(v for row in got["rotation"] for v in row), *got["translation"]]
    assert all(type(v) is float for v in values)


@pytest.mark.parametrize("spread", [150.0, 0.15])  # a GPS track in metres, and one a few cm long
def test_umeyama_refuses_points_on_one_line_relative_to_their_spread(spread):
    """Four points along x (out to ±``spread``) and off it by ±d, uncorrelated: the covariance's
    second singular value is d², refused when at most 1e-12 of the first, at any scale."""
    first = 0.5 * (spread**2 + (spread / 3) ** 2)

    def points(d):
        x = np.array([-1.0, -1 / 3, 1 / 3, 1.0]) * spread
        return np.column_stack([x, [d, -d, -d, d], np.zeros(4)])

    below, above = np.sqrt(0.2e-12 * first), np.sqrt(5e-12 * first)
    with pytest.raises(ValueError, match="one line"):
        umeyama(points(below), points(below))
    got = umeyama(points(above), points(above))
    assert got.scale == pytest.approx(1.0, abs=1e-6) and np.abs(got.rotation - np.eye(3)).max() < 1e-6


def test_frame_positions_at_their_boundaries():
    """Exactly three posed frames are enough; a pose written as text is read as a number and a
    dash is no pose; a missing ``gps_valid`` is not valid; heights are centred on their mean,
    and a missing or partly missing altitude puts every fix at height 0."""
    from night_pipeline.mapping.sfm_from_images import frame_positions

    frames = pd.DataFrame(
        {
            "path": ["a.png", "b.png", "c.png", "d.png"],
            "x": pd.Series(["0.5", "1.0", "2.0", "-"], dtype=object), "y": 0.0, "z": 1.5,
            "qw": 1.0, "qx": 0.0, "qy": 0.0, "qz": 0.0,
            "latitude": pd.Series([44.0, 44.0, 44.00001, 44.00002], dtype=object),
            "longitude": pd.Series([-96.0, -96.00001, -96.0, -96.0], dtype=object),
            "altitude": pd.Series([500.0, 502.0, 504.0, 506.0], dtype=object),
            "gps_valid": [True, True, True, None],
        }
    )  # fmt: skip
    positions, source = frame_positions(frames)
    assert source == "poses" and sorted(positions) == ["a.png", "b.png", "c.png"]
    assert positions["a.png"].tolist() == [0.5, 0.0, 1.5]
    assert frame_positions(frames.assign(x=["0.5", "1.0", "-", "-"]))[1] == "gps"  # two posed: too few

    gps = frames.assign(x=np.nan)
    positions, source = frame_positions(gps)
    assert source == "gps" and sorted(positions) == ["a.png", "b.png", "c.png"]  # d: gps_valid unknown
    assert [positions[n][2] for n in ("a.png", "b.png", "c.png")] == pytest.approx([-2.0, 0.0, 2.0])
    for no_height in (gps.drop(columns="altitude"), gps.assign(altitude=[500.0, np.nan, 504.0, 506.0])):
        positions, source = frame_positions(no_height)
        assert source == "gps" and [p[2] for p in positions.values()] == [0.0, 0.0, 0.0]
        # c is 1e-5 degrees north of a: 1.11 m (latitudes given as objects are read as numbers)
        assert positions["c.png"][1] - positions["a.png"][1] == pytest.approx(1.1132, abs=1e-4)


def test_reconstruct_maps_names_places_and_indexes_each_map(tmp_path, monkeypatch):
    """What :func:`reconstruct_maps` hands each reconstruction (a spy in its place): the frames in
    ``frame_id`` order, named by it, the known positions, RANSAC alignment for GPS fixes only, the
    map's name; and what it reports and indexes."""
    import night_pipeline.mapping.sfm_from_images as sfm
    from night_pipeline.mapping.sfm_map import MAPS_INDEX

    calls = []

    def spy(root, out, paths, **conf):
        calls.append({"root": root, "out": out, "paths": paths, **conf})
        Path(out).mkdir(parents=True)  # as reconstruct makes it
        return {"registered_frames": 3, "images": len(paths)}

    monkeypatch.setattr(sfm, "reconstruct", spy)
    frames = pd.DataFrame(
        {
            "frame_id": ["f2", "f0", "f1", "f3"], "path": ["c.png", "a.png", "b.png", "d.png"],
            "x": [2.0, 0.0, 1.0, np.nan], "y": 0.0, "z": 1.5, "qw": 1.0, "qx": 0.0, "qy": 0.0, "qz": 0.0,
            "latitude": [44.0, 44.0, 44.00001, 44.00002], "longitude": -96.0, "gps_valid": True,
        }
    )  # fmt: skip
    reports = sfm.reconstruct_maps(
        frames, "raw", tmp_path / "maps", ["sift_dark", "orb"], name="day_1", align_max_error_m=5.0, seed=3
    )
    assert [c["out"] for c in calls] == [tmp_path / "maps" / "sift_dark", tmp_path / "maps" / "orb"]
    first = calls[0]
    assert first["root"] == "raw" and first["paths"] == ["a.png", "b.png", "c.png", "d.png"]
    assert first["frame_ids"] == {"a.png": "f0", "b.png": "f1", "c.png": "f2", "d.png": "f3"}
    assert sorted(first["positions"]) == ["a.png", "b.png", "c.png"]
    assert first["align_max_error_m"] is None  # poses are exact: least squares
    assert first["name"] == "day_1 (sift_dark)" and calls[1]["name"] == "day_1 (orb)"
    assert first["features"] == "sift_dark" and first["camera"] is None and first["seed"] == 3
    assert reports["orb"] == {
        "method": "sfm_from_images",
        "placed": "SfM from images (aligned to the camera poses of 3 of 4 frames)",
        "positions": "poses",
        "registered_share": 0.75,
        "registered_frames": 3,
        "images": 4,
    }
    index = json.loads((tmp_path / "maps" / MAPS_INDEX).read_text())
    assert index == {"maps": ["sift_dark", "orb"], "method": "sfm_from_images"}

    calls.clear()
    gps = frames.assign(x=np.nan)
    reports = sfm.reconstruct_maps(gps, "raw", tmp_path / "gps", "orb", align_max_error_m=5.0)
    assert calls[0]["align_max_error_m"] == 5.0 and calls[0]["name"] == "map (orb)"
    assert reports["orb"]["placed"] == "SfM from images (aligned to the GPS fixes of 4 of 4 frames)"
    calls.clear()
    reports = sfm.reconstruct_maps(frames.assign(x=np.nan, gps_valid=False), "raw", tmp_path / "none", "orb")
    assert calls[0]["positions"] is None
    assert reports["orb"]["placed"] == "SfM from images (scale-free: no camera pose or GPS fix on 'map')"
    said = sfm.positions_said("none", 0, 4)
    assert said == "SfM from images (scale-free: no camera pose or GPS fix on the frames)"


def test_image_names_and_the_command_line_camera_refuse_what_they_cannot_use(tmp_path):
    from night_pipeline.mapping.sfm_from_images import _parse_camera, image_names

    with pytest.raises(ValueError, match=r"image folder .*missing does not exist"):
        image_names(tmp_path / "missing")
    (tmp_path / "notes.txt").write_text("no photo")
    with pytest.raises(ValueError, match=rf"no image \(.png, .jpg.*\) under {tmp_path}"):
        image_names(tmp_path)
    (tmp_path / "b").mkdir()
    for name in ("b/2.JPG", "a.png", "b/1.jpeg"):
        (tmp_path / name).write_bytes(b"")
    assert image_names(tmp_path) == ["a.png", "b/1.jpeg", "b/2.JPG"]
    assert _parse_camera(None) is None and _parse_camera("") is None
    assert _parse_camera("pinhole 320 256 277.1 277.1 160 128") == {
        "model": "PINHOLE", "width": 320, "height": 256, "fx": 277.1, "fy": 277.1, "cx": 160.0, "cy": 128.0
    }  # fmt: skip
    with pytest.raises(SystemExit, match=r"--camera: PINHOLE takes 4 parameters \(fx, fy, cx, cy\)"):
        _parse_camera("PINHOLE 320 256 277.1 160 128")


def test_the_camera_prior_and_the_mapper_options_say_what_the_settings_say():
    """The camera written into COLMAP's database (its model, the PINHOLE default, its parameters
    in COLMAP's order), and the incremental mapper's options: intrinsics refined only for a camera
    not given unless ``refine_intrinsics`` says otherwise, and each ``mapper`` key set where
    pycolmap has it (the pipeline's options, else the mapper's)."""
    from night_pipeline.mapping.sfm_from_images import _camera_prior, _mapper_options

    assert _camera_prior(None) == ("SIMPLE_RADIAL", "")
    radial = {"model": "simple_radial", "width": 320, "height": 256, "f": 280.0, "cx": 160.0, "cy": 128.0}
    radial["k"] = 0.01
    assert _camera_prior(radial) == ("SIMPLE_RADIAL", "280.0,160.0,128.0,0.01")
    pinhole = {"width": 320, "height": 256, "fx": 277.0, "fy": 276.0, "cx": 160.0, "cy": 128.0}
    assert _camera_prior(pinhole) == ("PINHOLE", "277.0,276.0,160.0,128.0")
    with pytest.raises(ValueError, match=r"^sfm_from_images\.camera: a PINHOLE camera needs"):
        _camera_prior({"width": 320, "height": 256, "fx": 277.0})

    def options(**settings):
        return _mapper_options({**SFM_DEFAULTS, **settings})

    refined = [
        "ba_refine_focal_length", "ba_refine_extra_params",
        "mapper.abs_pose_refine_focal_length", "mapper.abs_pose_refine_extra_params",
    ]  # fmt: skip

    def flags(o):
        return [getattr(o.mapper, k[7:]) if k.startswith("mapper.") else getattr(o, k) for k in refined]

    assert flags(options()) == [True] * 4  # no camera given: refined
    assert flags(options(camera=pinhole)) == [False] * 4  # kept as given
    assert flags(options(camera=pinhole, refine_intrinsics=True)) == [True] * 4
    assert flags(options(refine_intrinsics=False)) == [False] * 4
    o = options(seed=5, num_threads=2, mapper={"min_model_size": 4, "abs_pose_min_num_inliers": 21})
    assert (o.random_seed, o.mapper.random_seed, o.triangulation.random_seed, o.num_threads) == (5, 5, 5, 2)
    assert o.min_model_size == 4 and o.mapper.abs_pose_min_num_inliers == 21
    both = options(mapper={"max_focal_length_ratio": 7.0})  # a name of both: the pipeline's
    assert both.max_focal_length_ratio == 7.0 and both.mapper.max_focal_length_ratio != 7.0
    with pytest.raises(ValueError, match=r"pycolmap has no incremental-mapping option 'min_modell_size'"):
        options(mapper={"min_modell_size": 4})


def test_every_pair_is_matched_with_the_matcher_settings_and_written_for_colmap(day_drive, tmp_path):
    """``_match`` applies the matcher settings to each pair; ``_write_database`` imports the
    images with their keypoints and refuses, naming the first five, images COLMAP cannot import."""
    from night_pipeline.mapping.features import resolve_conf, to_colmap
    from night_pipeline.mapping.sfm_from_images import _match, _write_database

    root, table, _ = day_drive
    names = list(table["file"])[:3]
    features = {n: extract(read_frame(root / n), "sift_dark") for n in names}
    pairs = [(names[0], names[1]), (names[1], names[2])]
    conf = resolve_conf("sift_dark")
    loose = _match(pairs, features, conf, {"ratio": 0.95, "mutual": False})
    strict = _match(pairs, features, conf, {"ratio": 0.6, "mutual": True})
    assert list(strict) == pairs
    assert all(0 < len(strict[p]) < len(loose[p]) for p in pairs)

    import pycolmap

    keypoints = {n: to_colmap(f.points) for n, f in features.items()}
    ids = _write_database(tmp_path / "a.db", root, names, keypoints, ("SIMPLE_RADIAL", ""))
    assert sorted(ids) == sorted(names)
    with pycolmap.Database.open(str(tmp_path / "a.db")) as db:
        assert len(db.read_keypoints(ids[names[1]])) == len(features[names[1]])
    ghosts = [f"ghost_{i}.png" for i in range(6)]
    with pytest.raises(ValueError, match=r"could not import \['ghost_0.png', .*'ghost_4.png'\] from"):
        _write_database(tmp_path / "b.db", root, [names[0], *ghosts], keypoints, ("SIMPLE_RADIAL", ""))


def test_reconstruct_refuses_what_it_cannot_map_naming_the_set(day_drive, tmp_path):
    """A misspelt setting, two images given one name, a single image (found in the folder when no
    names are given) and a verification no pair passes: each refused with the set's name."""
    root, table, _ = day_drive
    names = list(table["file"])[:3]
    with pytest.raises(ValueError, match=r"Unknown parameter\(s\) \['min_registred'\] for sfm_from_images;"):
        reconstruct(root, tmp_path / "a", names, min_registred=2)
    same = dict.fromkeys(names[:2], "f0")
    with pytest.raises(ValueError, match=r"^sfm_from_images: day_1: frame_ids give two images the same name"):
        reconstruct(root, tmp_path / "b", names[:2], frame_ids=same, name="day_1")
    alone = tmp_path / "alone"
    alone.mkdir()
    (alone / "only.png").write_bytes((root / names[0]).read_bytes())
    with pytest.raises(ValueError, match=r"^sfm_from_images: day_1 has 1 image\(s\); SfM needs at least 2"):
        reconstruct(alone, tmp_path / "c", name="day_1")
    with pytest.raises(ValueError, match=r"0 of 3 images registered .*; 0 of 3 pairs passed geometric"):
        reconstruct(root, tmp_path / "d", names, features="sift_dark", verification={"min_inliers": 100_000})


def test_the_reconstruction_settings_reach_their_steps(day_drive, tmp_path):
    """Pairs (sequential, by retrieval, with their sizes), the matcher's ratio and the global
    descriptor's settings each change what the reconstruction does; a nested output is made."""
    from night_pipeline.pairing.retrieval import global_descriptor

    root, table, camera = day_drive
    names = list(table["file"])[:6]
    base = {"features": "sift_dark", "camera": camera, "mapper": {"min_model_size": 2}}
    sequential = {"method": "sequential", "overlap": 2}
    out = tmp_path / "nested" / "sequential" / "map"
    seq = reconstruct(root, out, names, pairs=sequential, retrieval={"size": [64, 48]}, **base)
    assert seq["pairs"] == 9  # each image with the next two: 5 + 4 of the 15 pairs
    retrieval = np.load(out / "retrieval.npy")
    assert retrieval.dtype == np.float32
    size = len(global_descriptor(read_frame(root / names[0]), size=(64, 48)))
    assert retrieval.shape == (seq["registered_frames"], size) and size != len(
        global_descriptor(read_frame(root / names[0]))
    )
    nearest = reconstruct(root, tmp_path / "nearest", names, pairs={"method": "retrieval", "num": 2}, **base)
    assert nearest["pairs"] < 15  # each image with its two most similar (num 10 would pair all 15)
    strict = reconstruct(root, tmp_path / "strict", names, pairs=sequential, matcher={"ratio": 0.6}, **base)
    assert 0 < strict["raw_matches"] < seq["raw_matches"]


def test_the_alignment_setting_reaches_the_alignment(day_drive, tmp_path, monkeypatch):
    """``align_max_error_m`` is handed on to :func:`align` (RANSAC over noisy fixes), and no
    setting means least squares."""
    import night_pipeline.mapping.sfm_from_images as sfm

    root, table, camera = day_drive
    names = list(table["file"])[:6]
    truth = {r.file: (r.x, r.y, r.z) for r in table.itertuples()}
    seen, real = [], sfm.align
    spy = lambda rec, positions, **kw: seen.append(kw) or real(rec, positions, **kw)  # noqa: E731
    monkeypatch.setattr(sfm, "align", spy)
    base = {"features": "sift_dark", "camera": camera, "mapper": {"min_model_size": 2}, "positions": truth}
    ransac = reconstruct(root, tmp_path / "ransac", names, align_max_error_m=2.0, **base)
    plain = reconstruct(root, tmp_path / "plain", names, **base)
    assert seen == [{"max_error_m": 2.0}, {"max_error_m": None}]
    assert ransac["aligned_to"] == plain["aligned_to"] == 6
    assert ransac["aligned_median_error_m"] < 0.5 and plain["aligned_median_error_m"] < 0.5
