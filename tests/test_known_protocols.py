"""Known answers for the protocols' gates in the stage plan and for the known map's thinned test set
(the survivors of mutation testing in stages.py and protocols.py that change a committed figure:
whether known_map runs at all, and which test patches its intervals are computed on)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from night_pipeline import protocols as prot
from night_pipeline.stages import plan_stages

BLOCKS = {
    "unseen_places": {"name": "unseen_places", "split": "by_place"},
    "known_map": {
        "name": "known_map",
        "split": "by_traversal",
        "train_traversals": ["night_1"],
        "test_traversals": ["night_2"],
        "test_patches_per_sign": 4,
    },
}


def _frames(nights: list[str]) -> pd.DataFrame:
    rows = [("d0", "day_1", "day")] + [(f"{t}_0", t, "night") for t in nights]
    # a day traversal called night_2 is not a night drive: only condition == night counts
    rows.append(("x0", "night_9", "day"))
    return pd.DataFrame(rows, columns=["frame_id", "traversal", "condition"])


def _gates(nights: list[str]) -> dict:
    plan = plan_stages(_frames(nights), {}, pd.DataFrame({"frame_id": [], "split": []}), protocols=BLOCKS)
    return {g: d for g, d in plan.items() if g.startswith("protocol:")}


def test_known_map_runs_only_with_both_its_night_drives_and_says_which_is_missing():
    both = _gates(["night_1", "night_2"])
    assert both == {
        "protocol:unseen_places": {"runs": True, "needs": "nothing more", "reason": None},
        "protocol:known_map": {"runs": True, "needs": "the night traversals it names", "reason": None},
    }
    one = _gates(["night_1"])
    assert one["protocol:unseen_places"] == both["protocol:unseen_places"]
    assert one["protocol:known_map"]["runs"] is False
    assert one["protocol:known_map"]["needs"] == "the night traversals it names"
    assert one["protocol:known_map"]["reason"] == (
        "night traversal(s) ['night_2'] not in this drive (night traversals: ['night_1']); "
        "it needs one night drive to fit on and another to test on (protocols.known_map)"
    )
    none = _gates([])["protocol:known_map"]["reason"]
    assert none.startswith(
        "night traversal(s) ['night_1', 'night_2'] not in this drive (night traversals: none)"
    )
    # no protocols block: no protocol gate
    plan = plan_stages(_frames([]), {}, pd.DataFrame({"frame_id": [], "split": []}))
    assert not [g for g in plan if g.startswith("protocol:")]


def test_a_protocol_by_place_runs_on_any_drive():
    assert prot.cannot_run(prot.Protocol.from_params(BLOCKS["unseen_places"]), _frames([])) is None


def _patches() -> pd.DataFrame:
    # sign a: 9 test patches, sign b: 2, sign c: 4 (in shuffled order), and 3 training patches
    rows = [(f"a_{i:02d}", "a", "test") for i in range(9)] + [(f"b_{i:02d}", "b", "test") for i in range(2)]
    rows += [(f"c_{i:02d}", "c", "test") for i in (3, 0, 2, 1)] + [(f"t_{i}", "a", "train") for i in range(3)]
    return pd.DataFrame(rows, columns=["patch_id", "object_id", "split"]).sample(frac=1.0, random_state=1)


def test_thinning_keeps_per_sign_patches_evenly_along_each_track():
    kept = prot.thin_test_patches(_patches(), 4)
    test = kept.loc[kept["split"] == "test", "patch_id"]
    # a: linspace(0, 8, 4) = 0, 2.67, 5.33, 8 -> 0, 3, 5, 8; b: both; c: all four, by patch_id
    assert sorted(test) == ["a_00", "a_03", "a_05", "a_08", "b_00", "b_01", "c_00", "c_01", "c_02", "c_03"]
    assert sorted(kept.loc[kept["split"] == "train", "patch_id"]) == ["t_0", "t_1", "t_2"]
    assert kept.index.tolist() == list(range(len(kept)))  # a fresh index: rows are read by position later
    assert (
        prot.thin_test_patches(_patches(), None) is not None
        and len(prot.thin_test_patches(_patches(), None)) == 18
    )
    one = prot.thin_test_patches(_patches(), 1)
    assert sorted(one.loc[one["split"] == "test", "patch_id"]) == ["a_00", "b_00", "c_00"]


def test_thin_patch_set_returns_the_kept_pairs_and_counts_them_in_the_report():
    index = _patches()
    pairs = {pid: np.full((2, 4), i, np.uint8) for i, pid in enumerate(index["patch_id"])}
    protocol = prot.Protocol.from_params(BLOCKS["known_map"])
    kept_pairs, kept, report = prot.thin_patch_set(pairs, index, {"pairs": 18}, protocol)
    assert set(kept_pairs) == set(kept["patch_id"]) and len(kept_pairs) == 13
    assert all(kept_pairs[p] is pairs[p] for p in kept_pairs)
    assert report == {"pairs": 18, "test_patches_per_sign": 4, "test_pairs_kept": 10}


def test_a_protocols_translation_overrides_merge_deeply_and_leave_the_base_untouched():
    base = {
        "checkpoint_dir": "data/06_models/translation/",
        "patch_pix2pix": {"epochs": 5, "lr": 2e-4},
        "clahe": {"clip_limit": 2.0},
        "x": 1,
    }
    protocol = prot.Protocol.from_params(
        {**BLOCKS["known_map"], "translation": {"patch_pix2pix": {"epochs": 12}, "x": {"y": 2}}}
    )
    out = prot.translation_settings(base, protocol)
    assert out["patch_pix2pix"] == {"epochs": 12, "lr": 2e-4}  # merged, not replaced
    assert out["x"] == {"y": 2}  # a dict over a number replaces it
    assert out["checkpoint_dir"] == "data/06_models/translation/known_map"  # its own folder, one slash
    assert base["patch_pix2pix"] == {"epochs": 5, "lr": 2e-4} and base["x"] == 1
    # a deep copy: a node changing its settings (even a block the protocol leaves alone) changes no other's
    out["patch_pix2pix"]["epochs"], out["clahe"]["clip_limit"] = 99, 9.0
    assert base["patch_pix2pix"]["epochs"] == 5 and base["clahe"] == {"clip_limit": 2.0}
    absolute = prot.translation_settings({**base, "checkpoint_dir": "/abs/ckpt"}, protocol)
    assert absolute["checkpoint_dir"] == "/abs/ckpt/known_map"


BY_TRAVERSAL = {"name": "known_map", "split": "by_traversal"}
BY_PLACE = {"name": "unseen_places", "split": "by_place"}


@pytest.mark.parametrize(
    ("block", "message"),
    [
        (
            {**BY_TRAVERSAL, "train_traversals": ["night_1"]},
            "by_traversal needs train_traversals and test_trav",
        ),
        (
            {**BY_TRAVERSAL, "test_traversals": ["night_2"]},
            "by_traversal needs train_traversals and test_trav",
        ),
        ({**BY_PLACE, "train_traversals": ["night_1"]}, "train/test_traversals belong to split by_traversal"),
        ({**BY_PLACE, "test_traversals": ["night_2"]}, "train/test_traversals belong to split by_traversal"),
        (
            {
                **BY_TRAVERSAL,
                "train_traversals": ["night_1", "night_2"],
                "test_traversals": ["night_2", "night_3"],
            },
            r"protocols.known_map: \['night_2'\] in both train_traversals and test_traversals",
        ),
        ({**BLOCKS["known_map"], "test_patches_per_sign": 0}, "protocols.known_map.test_patches_per_sign"),
        ({**BY_PLACE, "split": "by_sign"}, "protocols.unseen_places.split"),
    ],
)
def test_bad_protocol_blocks_are_named(block, message):
    with pytest.raises(ValueError, match=message):
        prot.Protocol.from_params(block)


def test_one_test_patch_per_sign_is_allowed():
    assert (
        prot.Protocol.from_params({**BLOCKS["known_map"], "test_patches_per_sign": 1}).test_patches_per_sign
        == 1
    )


def _plan(frames: pd.DataFrame, **settings) -> dict:
    return plan_stages(frames, {}, pd.DataFrame({"frame_id": [], "split": []}), **settings)


def test_poses_count_by_value_whatever_the_columns_types_and_the_index():
    from night_pipeline.stages import ADD_LABELS, ADD_POSES

    frames = pd.DataFrame({"frame_id": ["a", "b", "c"], "traversal": ["day_1", "day_1", "night_1"]})
    no_columns = _plan(frames, map_traversal="day_1")
    assert no_columns["pose_regression"] == {
        "runs": False,
        "needs": no_columns["pose_regression"]["needs"],
        "reason": f"no frame has a camera pose (0 of 3); add {ADD_POSES}",
    }
    assert no_columns["mapping"]["runs"] is False
    assert no_columns["segmentation_metrics"]["reason"] == (
        f"no instance label on a test frame (0 labelled frames in all); add {ADD_LABELS}"
    )
    # pose values as text (a CSV's metadata): numbers count, empty strings and words do not
    text = frames.assign(x=["1", "", "2"], y="0", z="0", qw="1", qx="0", qy="0", qz=["0", "0", "n/a"])
    plan = _plan(text, map_traversal="day_1")
    assert plan["pose_regression"]["runs"] is True and plan["mapping"]["runs"] is True  # frame a
    # the frame index's own labels (not 0..n-1): the map traversal's posed frame is found by label
    posed = pd.DataFrame(
        {"x": [np.nan, 1.0, np.nan], "y": 0.0, "z": 0.0, "qw": 1.0, "qx": 0.0, "qy": 0.0, "qz": 0.0}
    )
    relabelled = pd.concat([frames.assign(traversal=["night_1", "day_1", "night_1"]), posed], axis=1)
    relabelled.index = [7, 3, 5]
    assert _plan(relabelled, map_traversal="day_1")["mapping"]["runs"] is True
    unposed_map = relabelled.assign(traversal=["day_1", "night_1", "day_1"])
    mapping = _plan(unposed_map, map_traversal="day_1")["mapping"]
    assert (
        mapping["runs"] is False and "map traversal 'day_1' has a camera pose (0 of 2)" in mapping["reason"]
    )


def test_the_day_targets_join_into_one_table_and_the_protocols_stack():
    from night_pipeline.stages import StageSkipped

    table = pd.DataFrame({"method": ["a", "b"], "verified": [3.0, 1.0]})
    control = pd.DataFrame({"method": ["a", "b"], "verified": [2.0, 0.5]})
    joined, verdict = prot.join_day_targets(table, {"wins": True}, control, {"wins": False})
    assert joined.columns.tolist() == ["target", "method", "verified"]
    assert joined["target"].tolist() == ["map_day", "map_day", "control_day", "control_day"]
    assert joined.index.tolist() == [0, 1, 2, 3]
    assert verdict == {"wins": True, "control_day": {"wins": False}}
    for missing in [(None, {"wins": True}), (table, None)]:
        with pytest.raises(StageSkipped) as skipped:
            prot.join_day_targets(*missing, None, None)
        assert skipped.value.gate == "patch matching"
        assert skipped.value.reason == "no test patch was scored against the map's day drive"
    stacked = prot.stack({"unseen_places": table, "known_map": None, "other": control})
    assert stacked.index.tolist() == [0, 1, 2, 3] and stacked["verified"].tolist() == [3.0, 1.0, 2.0, 0.5]
    with pytest.raises(StageSkipped) as skipped:
        prot.stack({"unseen_places": None, "known_map": None})
    assert (skipped.value.gate, skipped.value.reason) == (
        "protocols",
        "no protocol made this table (unseen_places, known_map all left out)",
    )
    assert prot.collect({"a": {"x": 1}, "b": None}) == {"a": {"x": 1}}
    with pytest.raises(StageSkipped) as skipped:
        prot.collect({"a": None, "b": None})
    assert (skipped.value.gate, skipped.value.reason) == (
        "protocols",
        "no protocol made this result (a, b all left out)",
    )
