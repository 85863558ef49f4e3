"""Which data each of the six translation methods is fitted on (the spy test in test_nodes.py covers
three): frame methods the train split's frame pairs or unpaired frames, patch methods the train
split's patch pairs, never a test frame or a test patch."""

from __future__ import annotations

import cv2
import numpy as np
from tests.pipelines.translation.test_nodes import _params, _scene, _Spy

from night_pipeline.pipelines.translation.nodes import fit_translators
from night_pipeline.translation import registry
from night_pipeline.translation.registry import TRANSLATORS


def test_every_method_is_fitted_on_the_training_data_it_declares(tmp_path, monkeypatch):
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
