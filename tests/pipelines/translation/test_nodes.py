"""Node-level tests of the translation pipeline on a tiny constructed data set."""

from __future__ import annotations

import cv2
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from tests.support import EVALUATION_PARAMS

from night_pipeline.pipelines.translation.nodes import (
    convert_test_set,
    fit_translators,
    plot_translation_losses,
)

S = 32


def _scene(tmp_path):
    rng = np.random.default_rng(0)
    frame_rows, pair_rows, split_rows, patch_rows, pairs = [], [], [], [], {}
    for i in range(4):
        day = cv2.GaussianBlur(rng.uniform(0, 255, (64, 96)).astype(np.float32), (0, 0), 2).astype(np.uint8)
        night = (day // 4).astype(np.uint8)
        cv2.imwrite(str(tmp_path / f"d{i}.png"), day)
        cv2.imwrite(str(tmp_path / f"n{i}.png"), night)
        split = "train" if i < 3 else "test"
        frame_rows += [
            {"frame_id": f"d{i}", "path": f"d{i}.png", "condition": "day", "traversal": "day_1"},
            {"frame_id": f"n{i}", "path": f"n{i}.png", "condition": "night", "traversal": "night_1"},
        ]
        split_rows += [{"frame_id": f"d{i}", "split": split}, {"frame_id": f"n{i}", "split": split}]
        pair_rows.append(
            {
                "night_frame_id": f"n{i}",
                "day_frame_id": f"d{i}",
                "status": "verified",
                "homography": np.eye(3).ravel().tolist(),
            }
        )
        for k, (x0, y0) in enumerate([(8, 8), (40, 20)]):
            pid = f"n{i}_{k:02d}"
            pair = np.hstack([night[y0 : y0 + S, x0 : x0 + S], day[y0 : y0 + S, x0 : x0 + S]])
            pairs[pid] = lambda p=pair: p
            patch_rows.append(
                {
                    "patch_id": pid,
                    "night_frame_id": f"n{i}",
                    "split": split,
                    "patch_x0": x0,
                    "patch_y0": y0,
                    "size": S,
                    "object_id": f"sign_{k}",
                }
            )
    return (
        pd.DataFrame(patch_rows),
        pairs,
        pd.DataFrame(pair_rows),
        pd.DataFrame(frame_rows),
        pd.DataFrame(split_rows),
    )


def _params(tmp_path, enabled):
    tiny = {"ngf": 4, "ndf": 4, "n_epochs": 1, "n_epochs_decay": 1, "num_threads": 1}
    return {
        "raw_root": str(tmp_path),
        "seed": 0,
        "device": "cpu",
        "progress": False,
        "enabled": enabled,
        "checkpoint_dir": str(tmp_path / "ckpt"),
        "proposed_method": "patch_pix2pix",
        "data": {"max_frame_pairs": 2, "max_unpaired_frames": 2, "max_test_frames": 1},
        "methods": {
            "patch_pix2pix": {"image_size": S, "batch_size": 2, **tiny},
            "global_pix2pix": {"frame_size": [32, 32], "batch_size": 2, **tiny},
            "histogram_matching": {},
            "clahe": {},
        },
    }


def test_every_method_is_fitted_on_its_data_and_converts_the_test_set(tmp_path):
    patches, pairs, frame_pairs, frame_index, split = _scene(tmp_path)
    params = _params(tmp_path, ["patch_pix2pix", "global_pix2pix", "histogram_matching", "clahe"])
    translators, losses = fit_translators(patches, pairs, frame_pairs, frame_index, split, params)
    assert set(translators) == set(params["enabled"])
    assert set(losses) == {"patch_pix2pix", "global_pix2pix"}
    assert (losses["patch_pix2pix"]["lr"] > 0).all()
    assert (tmp_path / "ckpt" / "patch_pix2pix").exists(), "trainable methods checkpoint every epoch"
    cp, cf = convert_test_set(translators, patches, pairs, frame_pairs, frame_index, split, params)
    test_ids = patches.loc[patches["split"] == "test", "patch_id"]
    assert set(cp) == {f"{m}/{p}" for m in params["enabled"] for p in test_ids}
    assert set(cf) == {f"{m}/n3" for m in params["enabled"]}
    assert all(img.shape == (S, S) and img.dtype == np.uint8 for img in cp.values())
    # global methods are cut from their converted frame: same pixels in both outputs
    frame = cf["global_pix2pix/n3"]
    assert (cp["global_pix2pix/n3_01"] == frame[20:52, 40:72]).all()
    # the proposed method converts the signs only: its frame is the night frame outside the patches
    night = cv2.imread(str(tmp_path / "n3.png"), cv2.IMREAD_GRAYSCALE)
    proposed = cf["patch_pix2pix/n3"]
    assert (proposed[:, 80:] == night[:, 80:]).all()
    assert (proposed[20:52, 40:72] == cp["patch_pix2pix/n3_01"]).all()
    histogram = cf["histogram_matching/n3"]
    assert histogram.mean() > night.mean(), "the fitted tone curve brightens the night frame"
    fig = plot_translation_losses(losses)
    assert len(fig.axes) == 2
    plt.close(fig)


def test_without_training_patches_the_patch_methods_are_left_out_and_the_others_still_convert(
    tmp_path, caplog
):
    """conf/base_hard: pairing verified no night frame, so no patch pair; the map must still get
    the inputs that need none (CLAHE, and the tone curve fitted on whole frame pairs)."""
    patches, pairs, frame_pairs, frame_index, split = _scene(tmp_path)
    patches = patches.assign(split="test")
    params = _params(tmp_path, ["patch_pix2pix", "histogram_matching", "clahe"])
    with caplog.at_level("WARNING"):
        translators, losses = fit_translators(patches, pairs, frame_pairs, frame_index, split, params)
    assert set(translators) == {"histogram_matching", "clahe"}
    assert losses == {}
    assert "no training patch" in caplog.text
    assert "patch_pix2pix left out" in caplog.text
    assert not (tmp_path / "ckpt" / "patch_pix2pix").exists()
    cp, cf = convert_test_set(translators, patches, pairs, frame_pairs, frame_index, split, params)
    assert set(cf) == {f"{m}/n{i}" for m in translators for i in range(4)}  # every frame has test patches
    assert {k.split("/")[0] for k in cp} == {"histogram_matching", "clahe"}


class _Spy:
    """A translator that records what ``fit`` received (night and day images, as numbers)."""

    trainable = False

    def __init__(self, seen, name):
        self.seen, self.name = seen, name

    def fit(self, night, day, **_):
        self.seen[self.name] = ([float(np.mean(n)) for n in night], [float(np.mean(d)) for d in day])


def test_every_method_is_fitted_on_the_training_data_it_declares(tmp_path, monkeypatch):
    """Which data each of the six methods is fitted on: frame methods the train split's frame
    pairs or unpaired frames, patch methods the train split's patch pairs, never a test frame or
    a test patch (a node fitting on the test pairs would pass every other test here)."""
    from night_pipeline.translation import registry
    from night_pipeline.translation.registry import TRANSLATORS

    patches, pairs, frame_pairs, frame_index, split = _scene(tmp_path)
    for i in range(4):  # frames told apart by their mean: n<i> is 10 * (i + 1), d<i> 100 + that
        cv2.imwrite(str(tmp_path / f"n{i}.png"), np.full((64, 96), 10 * (i + 1), np.uint8))
        cv2.imwrite(str(tmp_path / f"d{i}.png"), np.full((64, 96), 100 + 10 * (i + 1), np.uint8))
    seen = {}
    monkeypatch.setattr(registry, "build_translator", lambda name, *a, **k: _Spy(seen, name))
    params = _params(tmp_path, sorted(TRANSLATORS))
    params["data"] = {"max_frame_pairs": None, "max_unpaired_frames": None}
    fit_translators(patches, pairs, frame_pairs, frame_index, split, params)
    assert set(seen) == set(TRANSLATORS) == {
        "patch_pix2pix", "global_pix2pix", "todaygan", "histogram_matching", "clahe", "gamma_clahe"
    }  # fmt: skip
    train = patches.loc[patches["split"] == "train", "patch_id"].tolist()
    assert len(train) == 6
    # each patch pair is night | day side by side: the means a patch method must have been given
    night_patch = sorted(float(np.mean(pairs[p]()[:, : pairs[p]().shape[1] // 2])) for p in train)
    day_patch = sorted(float(np.mean(pairs[p]()[:, pairs[p]().shape[1] // 2 :])) for p in train)
    for name in ("patch_pix2pix", "histogram_matching", "clahe", "gamma_clahe"):  # patch pairs first
        night, day = seen[name]
        assert sorted(night) == night_patch and sorted(day) == day_patch, name
    # frame methods: frames n0..n2 / d0..d2 (n3 / d3 are the test split)
    assert seen["global_pix2pix"] == ([10.0, 20.0, 30.0], [110.0, 120.0, 130.0])
    assert sorted(seen["todaygan"][0]) == [10.0, 20.0, 30.0]
    assert sorted(seen["todaygan"][1]) == [110.0, 120.0, 130.0]


def test_without_patches_each_method_fits_on_the_frames_it_can_use_or_is_left_out(tmp_path, caplog):
    """A drive without labels has no patches: histogram matching falls back to the aligned frame
    pairs, CLAHE needs nothing, patch pix2pix is left out with a line; whole frames are converted."""
    _, _, frame_pairs, frame_index, split = _scene(tmp_path)
    params = _params(tmp_path, ["patch_pix2pix", "global_pix2pix", "histogram_matching", "clahe"])
    translators, losses = fit_translators(None, {}, frame_pairs, frame_index, split, params)
    assert set(translators) == {"global_pix2pix", "histogram_matching", "clahe"}
    assert set(losses) == {"global_pix2pix"}
    assert "translation: patch_pix2pix left out: it fits on patch_pairs and this run has none" in caplog.text
    cp, cf = convert_test_set(translators, None, {}, frame_pairs, frame_index, split, params)
    assert cp == {} and set(cf) == {f"{m}/n3" for m in translators}
    night = cv2.imread(str(tmp_path / "n3.png"), cv2.IMREAD_GRAYSCALE)
    # fitted on night frames that are a quarter of their day frame: the curve brightens n3
    assert cf["histogram_matching/n3"].mean() > 2 * night.mean()


def test_a_learned_method_with_too_few_training_frames_is_left_out_and_the_others_run(tmp_path, caplog):
    patches, pairs, frame_pairs, frame_index, split = _scene(tmp_path)
    params = _params(tmp_path, ["global_pix2pix", "clahe"])
    params["data"] = {**params["data"], "max_frame_pairs": None, "min_training_images": 4}
    translators, losses = fit_translators(patches, pairs, frame_pairs, frame_index, split, params)
    assert set(translators) == {"clahe"} and losses == {}
    assert (
        "global_pix2pix left out: 3 night training image(s) of frame_pairs, fewer than "
        "translation.data.min_training_images (4)" in caplog.text
    )
    params["data"]["min_training_images"] = 3
    assert set(fit_translators(patches, pairs, frame_pairs, frame_index, split, params)[0]) == {
        "global_pix2pix",
        "clahe",
    }


def test_a_misspelt_data_declaration_is_an_error_not_a_silently_left_out_method(tmp_path, monkeypatch):
    from night_pipeline.translation import registry
    from night_pipeline.translation.clahe import Clahe

    class Misspelt(Clahe):
        fits_on = ("frame_pair",)

    patches, pairs, frame_pairs, frame_index, split = _scene(tmp_path)
    monkeypatch.setattr(registry, "get_translator_class", lambda name: Misspelt)
    with pytest.raises(ValueError, match="unknown kind of training data 'frame_pair'"):
        fit_translators(patches, pairs, frame_pairs, frame_index, split, _params(tmp_path, ["clahe"]))


def test_a_named_variant_runs_its_method_as_configured_with_its_own_keys_beside_it(tmp_path):
    patches, pairs, frame_pairs, frame_index, split = _scene(tmp_path)
    params = _params(tmp_path, ["patch_pix2pix", "pix2pix_two_epochs", "clahe", "clahe_strong"])
    params["methods"]["pix2pix_two_epochs"] = {"method": "patch_pix2pix", "n_epochs": 2}
    params["methods"]["clahe_strong"] = {"method": "clahe", "clip_limit": 40.0}
    translators, losses = fit_translators(patches, pairs, frame_pairs, frame_index, split, params)
    assert translators["pix2pix_two_epochs"].params["n_epochs"] == 2
    assert translators["pix2pix_two_epochs"].params["ngf"] == 4, "the method's configured block underneath"
    assert len(losses["pix2pix_two_epochs"]) == len(losses["patch_pix2pix"]) + 1
    assert (tmp_path / "ckpt" / "pix2pix_two_epochs").exists(), "a checkpoint of its own"
    cp, _ = convert_test_set(translators, patches, pairs, frame_pairs, frame_index, split, params)
    pid = patches.loc[patches["split"] == "test", "patch_id"].iloc[0]
    assert not np.array_equal(cp[f"clahe/{pid}"], cp[f"clahe_strong/{pid}"])
    params["methods"]["clahe_strong"]["method"] = "clahee"
    with pytest.raises(ValueError, match="Unknown translation method 'clahee'"):
        fit_translators(patches, pairs, frame_pairs, frame_index, split, params)


def _with_unpaired_test_frames(tmp_path, scene):
    """The scene plus night test frames n4..n6 that pairing verified no day frame for (no patches)."""
    patches, pairs, frame_pairs, frame_index, split = scene
    rng = np.random.default_rng(1)
    rows, pair_rows = [], []
    for i in (4, 5, 6):
        night = (rng.uniform(0, 60, (64, 96))).astype(np.uint8)
        cv2.imwrite(str(tmp_path / f"n{i}.png"), night)
        rows.append({"frame_id": f"n{i}", "path": f"n{i}.png", "condition": "night", "traversal": "night_1"})
        pair_rows.append(
            {"night_frame_id": f"n{i}", "day_frame_id": None, "status": "unverified", "homography": None}
        )
    frame_index = pd.concat([frame_index, pd.DataFrame(rows)], ignore_index=True)
    split = pd.concat(
        [split, pd.DataFrame({"frame_id": ["n4", "n5", "n6"], "split": "test"})], ignore_index=True
    )
    frame_pairs = pd.concat([frame_pairs, pd.DataFrame(pair_rows)], ignore_index=True)
    return patches, pairs, frame_pairs, frame_index, split


def test_frame_methods_convert_every_queried_night_frame_the_patch_paste_only_the_paired(tmp_path):
    """Issue 31: every night test frame of map_localization's stride is a query of every input. A
    frame method maps a frame by itself, so it converts the unpaired n4..n6 too (CLAHE: exactly
    OpenCV's CLAHE of the frame); the patch paste has no patches there and keeps to n3."""
    from night_pipeline.evaluation.scoring import score_frames

    scene = _with_unpaired_test_frames(tmp_path, _scene(tmp_path))
    params = _params(tmp_path, ["patch_pix2pix", "global_pix2pix", "histogram_matching", "clahe"])
    translators, _ = fit_translators(*scene, params)
    cp, cf = convert_test_set(translators, *scene, params, None, {"stride": 1, "split": "test"})
    assert set(cf) == {
        f"{m}/{f}"
        for m in ("global_pix2pix", "histogram_matching", "clahe")
        for f in ("n3", "n4", "n5", "n6")
    } | {"patch_pix2pix/n3"}
    n4 = cv2.imread(str(tmp_path / "n4.png"), cv2.IMREAD_GRAYSCALE)
    expected = cv2.createCLAHE(clipLimit=2.0, tileGridSize=(8, 8)).apply(n4)
    assert np.array_equal(cf["clahe/n4"], expected) and not np.array_equal(expected, n4)
    # the test patches are unchanged: cut from the converted n3 as before
    assert set(cp) == {f"{m}/n3_{k:02d}" for m in params["enabled"] for k in (0, 1)}
    # map_localization's stride: every 2nd night test frame in frame order (n3, n5) besides the paired n3
    _, strided = convert_test_set(translators, *scene, params, None, {"stride": 2, "split": "test"})
    assert {k for k in strided if k.startswith("clahe/")} == {"clahe/n3", "clahe/n5"}
    assert "patch_pix2pix/n5" not in strided
    # the frame matching table still scores the paired frame only, with or without the patch paste
    eval_params = {**EVALUATION_PARAMS, "raw_root": str(tmp_path)}
    frame_methods = {k: v for k, v in cf.items() if not k.startswith("patch_pix2pix/")}
    for converted in (cf, frame_methods):
        assert set(score_frames(converted, scene[2], scene[3], eval_params)["frame_id"]) == {"n3"}
