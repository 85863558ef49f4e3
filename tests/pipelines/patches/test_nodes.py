"""Node-level tests of the patches pipeline on small constructed scenes."""

from __future__ import annotations

import cv2
import numpy as np
import pandas as pd
import pytest

from night_pipeline.annotation.masks import encode_rle
from night_pipeline.geometry import Intrinsics, Pose, camera_rotation, project
from night_pipeline.pipelines.patches.nodes import (
    check_translation_sizes,
    collect_semantic_objects,
    extract_control_patch_pairs,
    extract_patch_pairs,
    locate_street_lamps,
    select_protocol_instances,
    split_for_protocol,
)

UNSEEN = {"name": "unseen_places", "split": "by_place"}
KNOWN = {"name": "known_map", "split": "by_traversal", "train_traversals": ["night_a"],
         "test_traversals": ["night_b"], "instances": "ground_truth"}

W, H = 320, 240
PARAMS = {
    "patch_classes": ["traffic_sign"],
    "lamp_classes": ["street_lamp"],
    "patch_size": 64,
    "min_score": 0.5,
    "min_object_area_px": 20,
    "align_on": "object",
    "min_alignment_score": 0.5,
    "margin_px": 8,
    "search_px": 16,
    "track_max_gap": 2,
    "min_lamp_views": 3,
}


def _box(x0, y0, x1, y1):
    m = np.zeros((H, W), bool)
    m[y0:y1, x0:x1] = True
    return m


def _coco(objects):
    """objects: (frame_id, class, mask, object_id)"""
    frames = sorted({o[0] for o in objects})
    images = [{"id": i + 1, "frame_id": f, "width": W, "height": H} for i, f in enumerate(frames)]
    cats = [{"id": 1, "name": "traffic_sign"}, {"id": 2, "name": "street_lamp"}]
    cid = {"traffic_sign": 1, "street_lamp": 2}
    anns = [
        {
            "id": k + 1,
            "image_id": frames.index(f) + 1,
            "category_id": cid[c],
            "segmentation": encode_rle(m),
            "object_id": oid,
        }
        for k, (f, c, m, oid) in enumerate(objects)
    ]
    return {"images": images, "categories": cats, "annotations": anns}


def _instances(rows):
    return pd.DataFrame(
        [
            {
                "frame_id": f,
                "class": c,
                "score": s,
                "x0": float(np.nonzero(m)[1].min()),
                "y0": float(np.nonzero(m)[0].min()),
                "x1": float(np.nonzero(m)[1].max() + 1),
                "y1": float(np.nonzero(m)[0].max() + 1),
                "rle": encode_rle(m)["counts"],
                "height": H,
                "width": W,
                "source": "predicted",
                "model": "m",
            }
            for f, c, s, m in rows
        ]
    )


def _frame_index(n=6):
    return pd.DataFrame(
        [
            {
                "frame_id": f"n{i}",
                "traversal": "night_1",
                "condition": "night",
                "seq": i,
                "path": f"n{i}.png",
                "camera": "cam0",
            }
            for i in range(n)
        ]
        + [
            {
                "frame_id": "d0",
                "traversal": "day_1",
                "condition": "day",
                "seq": 0,
                "path": "d0.png",
                "camera": "cam0",
            }
        ]
    )


def _split(test_frames=("n3", "n4", "n5")):
    fi = _frame_index()
    return pd.DataFrame(
        {
            "frame_id": fi["frame_id"],
            "split": ["test" if f in test_frames else "train" for f in fi["frame_id"]],
            "place_id": [0, 0, 0, 1, 1, 1, 0],
        }
    )


def test_objects_take_labels_from_training_frames_and_detections_everywhere():
    sign_a = [_box(100 + 4 * i, 80, 120 + 4 * i, 100) for i in range(6)]
    coco = _coco([(f"n{i}", "traffic_sign", sign_a[i], "traffic_sign_001") for i in range(6)])
    inst = _instances(
        [(f"n{i}", "traffic_sign", 0.9, sign_a[i]) for i in (3, 4, 5)]
        + [
            ("n4", "traffic_sign", 0.9, _box(250, 20, 270, 40)),  # a false positive
            ("n4", "traffic_sign", 0.2, _box(10, 10, 30, 30)),
        ]
    )  # below min_score
    objs = collect_semantic_objects(_frame_index(), coco, inst, _split(), PARAMS)
    labelled = objs[objs["role"] == "labelled"]
    assert set(labelled["frame_id"]) == {"n0", "n1", "n2"}, "labels of test frames are never used"
    detected = objs[objs["role"] == "detected"]
    assert len(detected) == 4
    true_hits = detected[detected["x0"] < 200]
    assert (true_hits["object_id"] == "traffic_sign_001").all()
    assert true_hits["track_id"].nunique() == 1
    fp = detected[detected["x0"] > 200]
    assert fp["truth_object_id"].isna().all() and fp["object_id"].iloc[0] == fp["track_id"].iloc[0]


def _pair_scene(tmp_path, parallax=(4.0, -3.0)):
    rng = np.random.default_rng(0)
    bg = cv2.GaussianBlur(rng.uniform(0, 255, (H, W)).astype(np.float32), (0, 0), 2)
    bg = cv2.normalize(bg, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    h = np.array([[1.02, 0.0, -5.0], [0.0, 1.02, 3.0], [0.0, 0.0, 1.0]])  # day -> night
    night = cv2.warpPerspective(bg, h, (W, H)) // 4
    sign = np.zeros((24, 24), np.uint8)
    cv2.circle(sign, (12, 12), 11, 220, -1)
    cv2.putText(sign, "7", (6, 19), cv2.FONT_HERSHEY_SIMPLEX, 0.6, 30, 2)
    night[100:124, 150:174] = np.maximum(night[100:124, 150:174], sign)
    corner = np.linalg.inv(h) @ [150.0, 100.0, 1.0]
    m = np.float32([[1, 0, corner[0] / corner[2] + parallax[0]], [0, 1, corner[1] / corner[2] + parallax[1]]])
    day = bg.copy()
    pasted = cv2.warpAffine(sign, m, (W, H))
    inside = cv2.warpAffine(np.full_like(sign, 255), m, (W, H)) > 128
    day[inside] = pasted[inside]
    for i in range(6):
        cv2.imwrite(str(tmp_path / f"n{i}.png"), night)
    cv2.imwrite(str(tmp_path / "d0.png"), day)
    return h, _box(150, 100, 174, 124)


def _objects_for(mask, frames, split="train", object_id="traffic_sign_001"):
    ys, xs = np.nonzero(mask)
    return pd.DataFrame(
        [
            {
                "frame_id": f,
                "cls": None,
                "class": "traffic_sign",
                "source": "ground_truth",
                "role": "labelled" if split != "test" else "detected",
                "score": 1.0,
                "x0": xs.min(),
                "y0": ys.min(),
                "x1": xs.max() + 1,
                "y1": ys.max() + 1,
                "cx": xs.mean() + 0.5,
                "cy": ys.mean() + 0.5,
                "area": int(mask.sum()),
                "rle": encode_rle(mask)["counts"],
                "height": H,
                "width": W,
                "object_id": object_id,
                "condition": "night",
                "split": split,
                "traversal": "night_1",
                "seq": int(f[1:]),
                "truth_object_id": object_id,
                "track_id": None,
            }
            for f in frames
        ]
    ).drop(columns="cls")


def _pairs(h, frames, status="verified"):
    return pd.DataFrame(
        [
            {
                "night_frame_id": f,
                "day_frame_id": "d0",
                "gps_distance_m": 1.0,
                "inliers": 50,
                "homography": h.ravel().tolist(),
                "status": status,
            }
            for f in frames
        ]
    )


def test_pairs_are_aligned_per_object_and_written_side_by_side(tmp_path):
    h, mask = _pair_scene(tmp_path)
    objs = _objects_for(mask, ["n0"])
    images, index, report = extract_patch_pairs(
        objs, _frame_index(), _pairs(h, ["n0"]), {**PARAMS, "raw_root": str(tmp_path)}
    )
    assert len(index) == 1 and report["pairs_per_split"] == {"train": 1}
    row = index.iloc[0]
    assert (row.parallax_dx, row.parallax_dy) == pytest.approx((4.0, -3.0), abs=1.0)
    pair = images[row.patch_id]()
    assert pair.shape == (64, 128)
    night_patch, day_patch = pair[:, :64], pair[:, 64:]
    y0, x0 = 100 - row.patch_y0, 150 - row.patch_x0
    face = (
        night_patch[y0 : y0 + 24, x0 : x0 + 24].astype(float),
        day_patch[y0 : y0 + 24, x0 : x0 + 24].astype(float),
    )
    assert np.corrcoef(face[0].ravel(), face[1].ravel())[0, 1] > 0.8
    assert row.object_coverage == pytest.approx(24 * 24 / 64**2)


def test_aligning_on_the_window_aligns_the_background_a_sign_with_parallax_stands_on(tmp_path):
    h, mask = _pair_scene(tmp_path)
    objs = _objects_for(mask, ["n0"])
    args = (objs, _frame_index(), _pairs(h, ["n0"]))
    # a 128-px window around a 24-px sign: mostly background, as around a real sign
    params = {**PARAMS, "raw_root": str(tmp_path), "patch_size": 128}
    on = {a: extract_patch_pairs(*args, {**params, "align_on": a}) for a in ("object", "patch")}

    def background_correlation(images, index):
        pair = images[index.iloc[0].patch_id]().astype(float)
        y0, x0 = 100 - index.iloc[0].patch_y0, 150 - index.iloc[0].patch_x0
        keep = np.ones((128, 128), bool)
        keep[max(y0 - 6, 0) : y0 + 30, max(x0 - 6, 0) : x0 + 30] = False  # the sign and its parallax
        return np.corrcoef(pair[:, :128][keep], pair[:, 128:][keep])[0, 1]

    patch_row = on["patch"][1].iloc[0]
    # the frame homography already fits the background: the window needs no correction
    assert (patch_row.parallax_dx, patch_row.parallax_dy) == pytest.approx((0.0, 0.0), abs=1.0)
    assert background_correlation(*on["patch"][:2]) > 0.9
    assert background_correlation(*on["patch"][:2]) > background_correlation(*on["object"][:2]) + 0.2
    with pytest.raises(ValueError, match="patches.align_on"):
        extract_patch_pairs(*args, {**params, "align_on": "sign"})


def test_16_bit_frames_are_read_on_their_dtype_range_like_pairing_reads_them(tmp_path):
    h, mask = _pair_scene(tmp_path)
    params = {**PARAMS, "raw_root": str(tmp_path)}
    args = (_objects_for(mask, ["n0"]), _frame_index(), _pairs(h, ["n0"]))
    images8, index8, _ = extract_patch_pairs(*args, params)
    for name in ("n0.png", "d0.png"):  # the same frames as a 16-bit camera writes them
        img = cv2.imread(str(tmp_path / name), cv2.IMREAD_UNCHANGED)
        cv2.imwrite(str(tmp_path / name), img.astype(np.uint16) * 257)
    images16, index16, _ = extract_patch_pairs(*args, params)
    pair8, pair16 = images8[index8.iloc[0].patch_id](), images16[index16.iloc[0].patch_id]()
    assert pair16.dtype == np.uint8
    # the night half keeps its levels: stretched to its own maximum (the sign's 220) it would be 16 % brighter
    assert np.abs(pair16.astype(int) - pair8.astype(int)).max() <= 1


def test_a_patch_says_whether_it_shows_a_true_object(tmp_path):
    h, mask = _pair_scene(tmp_path)
    params = {**PARAMS, "raw_root": str(tmp_path)}
    objs = _objects_for(mask, ["n0"])
    _, labelled, _ = extract_patch_pairs(objs, _frame_index(), _pairs(h, ["n0"]), params)
    # a detection no true sign was matched to keeps its track as identity, and is no true object
    unmatched = objs.assign(truth_object_id=None, track_id="track_7", object_id="track_7")
    _, detected, _ = extract_patch_pairs(unmatched, _frame_index(), _pairs(h, ["n0"]), params)
    assert labelled["true_object"].tolist() == [True] and detected["true_object"].tolist() == [False]


def test_unverified_frames_misaligned_objects_and_split_crossing_objects_are_dropped(tmp_path):
    h, mask = _pair_scene(tmp_path)
    params = {**PARAMS, "raw_root": str(tmp_path)}
    objs = _objects_for(mask, ["n0"])
    _, index, report = extract_patch_pairs(objs, _frame_index(), _pairs(h, ["n0"], "unverified"), params)
    assert index.empty and report["dropped"] == {"night_frame_not_verified": 1}
    wrong = np.array([[1.0, 0, 60.0], [0, 1.0, 40.0], [0, 0, 1]])  # points at another place
    _, index, report = extract_patch_pairs(objs, _frame_index(), _pairs(wrong, ["n0"]), params)
    assert index.empty and report["dropped"] == {"alignment_below_threshold": 1}
    # the same sign labelled in a train frame and detected in a test frame: kept on one side only
    small = _box(150, 100, 174, 112)
    both = pd.concat(
        [_objects_for(mask, ["n0"]), _objects_for(small, ["n3"], split="test")], ignore_index=True
    )
    _, index, report = extract_patch_pairs(both, _frame_index(), _pairs(h, ["n0", "n3"]), params)
    assert list(index["split"]) == ["train"]
    assert report["dropped"] == {"object_belongs_to_another_split": 1}


def test_lamps_are_triangulated_from_consecutive_detections():
    intr = Intrinsics.from_fov(W, H, 60.0)
    lamp = np.array([20.0, -4.0, 6.0])
    rows, frames = [], []
    for i in range(4):
        pose = Pose(np.array([2.0 * i, 0.0, 1.4]), camera_rotation(0.0))
        uv, _ = project(lamp, pose, intr)
        q = pose.quaternion
        frames.append(
            {
                "frame_id": f"n{i}",
                "camera": "cam0",
                "x": 2.0 * i,
                "y": 0.0,
                "z": 1.4,
                "qw": q[0],
                "qx": q[1],
                "qy": q[2],
                "qz": q[3],
            }
        )
        rows.append(
            {
                "frame_id": f"n{i}",
                "class": "street_lamp",
                "role": "detected",
                "track_id": "t:lamp:0",
                "object_id": "t:lamp:0",
                "condition": "night",
                "cx": uv[0, 0],
                "cy": uv[0, 1],
                "x0": 0,
                "y0": 0,
                "x1": 1,
                "y1": 1,
                "score": 0.9,
                "source": "predicted",
            }
        )
    lamps = locate_street_lamps(pd.DataFrame(rows), pd.DataFrame(frames), {"cam0": intr.to_dict()}, PARAMS)
    assert len(lamps) == 4
    assert lamps[["lamp_x", "lamp_y", "lamp_z"]].iloc[0].to_numpy(float) == pytest.approx(lamp, abs=1e-3)
    assert (lamps["views"] == 4).all()


def test_sizes_the_translators_cannot_take_stop_the_run_before_any_work():
    translation = {
        "enabled": ["patch_pix2pix", "global_pix2pix"],
        "methods": {
            "patch_pix2pix": {"image_size": 64, "ngf": 4, "ndf": 4},
            "global_pix2pix": {"frame_size": [64, 48], "ngf": 4, "ndf": 4},
        },
    }
    checked = check_translation_sizes(PARAMS, translation)
    assert checked["patch_size"] == 64 and set(checked["methods"]) == {"patch_pix2pix", "global_pix2pix"}
    with pytest.raises(ValueError, match="patches.patch_size is 96 but translation.methods.patch_pix2pix"):
        check_translation_sizes({**PARAMS, "patch_size": 96}, translation)
    bad = {
        "enabled": ["global_pix2pix"],
        "methods": {"global_pix2pix": {"frame_size": [100, 48], "depth": 5}},
    }
    with pytest.raises(ValueError, match="global_pix2pix cannot take its input.*100"):
        check_translation_sizes(PARAMS, bad)


def _sign_in_a_train_and_a_test_frame(tmp_path):
    h, mask = _pair_scene(tmp_path)
    small = _box(150, 100, 174, 112)
    both = pd.concat(
        [_objects_for(mask, ["n0"]), _objects_for(small, ["n3"], split="test")], ignore_index=True
    )
    return h, both, {**PARAMS, "raw_root": str(tmp_path)}


def test_the_known_map_keeps_a_sign_on_both_sides_and_unseen_places_on_one(tmp_path):
    h, both, params = _sign_in_a_train_and_a_test_frame(tmp_path)
    args = (both, _frame_index(), _pairs(h, ["n0", "n3"]), params)
    assert extract_patch_pairs(*args, UNSEEN)[1]["split"].tolist() == ["train"]
    _, index, report = extract_patch_pairs(*args, {**KNOWN, "test_patches_per_sign": 1})
    assert sorted(index["split"]) == ["test", "train"], "the test drive revisits the training sign"
    assert report["test_pairs_kept"] == 1 and "object_belongs_to_another_split" not in report["dropped"]


def test_control_day_pairs_are_the_test_patches_night_windows_against_another_day_frame(tmp_path):
    h, both, params = _sign_in_a_train_and_a_test_frame(tmp_path)
    images, index, _ = extract_patch_pairs(both, _frame_index(), _pairs(h, ["n0", "n3"]), params, KNOWN)
    control = _pairs(h, ["n0", "n3"])  # the same day frame stands for the control drive here
    pairs, control_index = extract_control_patch_pairs(both, _frame_index(), control, index, params, KNOWN)
    test = index[index["split"] == "test"]
    assert control_index["patch_id"].tolist() == test["patch_id"].tolist(), "the scored test patches"
    for pid in test["patch_id"]:
        assert np.array_equal(pairs[pid]()[:, :64], images[pid]()[:, :64]), "the same night window"


def test_the_protocol_split_and_instance_source(tmp_path):
    frames = _frame_index()
    frames["traversal"] = np.where(frames["frame_id"] < "n3", "night_a", "night_b")
    split = _split()
    mask = _box(150, 100, 174, 124)
    truth = _coco([("n3", "traffic_sign", mask, "traffic_sign_001")])
    truth["annotations"][0]["bbox"] = [150, 100, 24, 24]
    predicted = _instances([])
    known_split = split_for_protocol(frames, split, KNOWN)
    assert known_split.set_index("frame_id").loc[["n0", "n3"], "split"].tolist() == ["train", "test"]
    assert select_protocol_instances(predicted, truth, KNOWN)["frame_id"].tolist() == ["n3"], "the truth"
    pd.testing.assert_frame_equal(split_for_protocol(frames, split, UNSEEN), split)
    assert select_protocol_instances(predicted, truth, UNSEEN) is predicted


def test_a_protocol_the_drive_cannot_run_is_left_out_with_the_plans_reason():
    from night_pipeline.stages import StageSkipped, plan_stages

    frames = _frame_index()
    frames["traversal"] = "night_a"  # no night_b to test on
    plan = plan_stages(frames, {"images": [], "annotations": []}, _split(), protocols={"known_map": KNOWN})
    assert not plan["protocol:known_map"]["runs"]
    assert "night traversal(s) ['night_b'] not in this drive" in plan["protocol:known_map"]["reason"]
    left_out = r"protocol:known_map left out: night traversal\(s\) \['night_b'\]"
    with pytest.raises(StageSkipped, match=left_out):
        split_for_protocol(frames, _split(), KNOWN)
    no_labels = {"images": [], "annotations": []}
    unseen = plan_stages(frames, no_labels, _split(), protocols={"unseen_places": UNSEEN})
    assert unseen["protocol:unseen_places"]["runs"]
