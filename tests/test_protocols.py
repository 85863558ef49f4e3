"""The evaluation protocols on constructed frame tables: who fits, who is tested, what is kept."""

from __future__ import annotations

import pandas as pd
import pytest

from night_pipeline import protocols
from night_pipeline.checks import ParameterError
from night_pipeline.protocols import Protocol
from night_pipeline.stages import StageSkipped

KNOWN_MAP = {
    "name": "known_map",
    "split": "by_traversal",
    "train_traversals": ["night_1"],
    "test_traversals": ["night_2"],
    "instances": "ground_truth",
}


def _frames() -> tuple[pd.DataFrame, pd.DataFrame]:
    """Four traversals over two places (A: train, B: test, by place)."""
    rows, split = [], []
    for trav in ("day_1", "day_2", "night_1", "night_2", "night_3"):
        for k, place in enumerate("AABB"):
            fid = f"{trav}_{k}"
            rows.append({"frame_id": fid, "traversal": trav, "condition": trav.split("_")[0]})
            split.append({"frame_id": fid, "split": "train" if place == "A" else "test", "place_id": place})
    return pd.DataFrame(rows), pd.DataFrame(split)


def test_by_place_is_the_annotation_split_itself():
    frames, split = _frames()
    out = protocols.protocol_split(Protocol.from_params({"name": "unseen_places"}), frames, split)
    pd.testing.assert_frame_equal(out, split)


def test_by_traversal_fits_on_every_frame_of_one_night_drive_and_tests_on_another():
    frames, split = _frames()
    out = protocols.protocol_split(Protocol.from_params(KNOWN_MAP), frames, split).set_index("frame_id")
    assert (out.loc[[f"night_1_{k}" for k in range(4)], "split"] == "train").all(), "every place of night_1"
    assert (out.loc[[f"night_2_{k}" for k in range(4)], "split"] == "test").all(), "every place of night_2"
    assert (out.loc[[f"night_3_{k}" for k in range(4)], "split"] == "unused").all()
    day = out.index.str.startswith("day")
    assert out.loc[day, "split"].tolist() == split.set_index("frame_id").loc[out.index[day], "split"].tolist()
    assert out["place_id"].tolist() == split["place_id"].tolist(), "places kept for resampling"


def test_a_drive_without_the_named_night_traversal_leaves_the_protocol_out_naming_it():
    frames, split = _frames()
    frames = frames[frames["traversal"] != "night_2"]
    with pytest.raises(StageSkipped, match=r"\['night_2'\].*night_1"):
        protocols.protocol_split(Protocol.from_params(KNOWN_MAP), frames, split)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"test_traversals": ["night_1"]}, "in both"),
        ({"test_traversals": []}, "needs train_traversals and test_traversals"),
        ({"split": "by_place"}, "belong to split by_traversal"),
        ({"instances": "predicted"}, "instances"),
        ({"test_patches_per_sign": 0}, "test_patches_per_sign"),
        ({"tran_traversals": ["night_1"]}, "unknown key"),
    ],
)
def test_a_bad_protocol_block_names_the_key(change, message):
    with pytest.raises(ParameterError, match=message):
        Protocol.from_params({**KNOWN_MAP, **change})


def test_a_protocol_block_must_carry_its_name():
    with pytest.raises(ParameterError, match="name"):
        Protocol.from_params({"split": "by_place"})


def test_thinning_keeps_at_most_n_test_patches_per_sign_spread_along_its_track():
    rows = [{"patch_id": f"t{i:02d}", "object_id": "sign_a", "split": "test"} for i in range(9)]
    rows += [{"patch_id": "u00", "object_id": "sign_b", "split": "test"}]
    rows += [{"patch_id": f"r{i:02d}", "object_id": "sign_a", "split": "train"} for i in range(5)]
    kept = protocols.thin_test_patches(pd.DataFrame(rows), 3)
    test = kept[kept["split"] == "test"]
    assert test.loc[test["object_id"] == "sign_a", "patch_id"].tolist() == ["t00", "t04", "t08"]
    assert test.loc[test["object_id"] == "sign_b", "patch_id"].tolist() == ["u00"], (
        "a short track is kept whole"
    )
    assert (kept["split"] == "train").sum() == 5, "training patches untouched"
    assert protocols.thin_test_patches(pd.DataFrame(rows), None).equals(pd.DataFrame(rows))


def test_translation_overrides_merge_into_the_methods_and_checkpoints_stay_apart():
    base = {
        "checkpoint_dir": "data/06_models/translation/checkpoints",
        "enabled": ["patch_pix2pix", "clahe"],
        "methods": {
            "patch_pix2pix": {"ngf": 32, "n_epochs": 3, "n_epochs_decay": 3},
            "clahe": {"clip_limit": 2.0},
        },
    }
    protocol = Protocol.from_params(
        {**KNOWN_MAP, "translation": {"methods": {"patch_pix2pix": {"n_epochs": 12}}}}
    )
    out = protocols.translation_settings(base, protocol)
    assert out["methods"]["patch_pix2pix"] == {"ngf": 32, "n_epochs": 12, "n_epochs_decay": 3}
    assert out["methods"]["clahe"] == {"clip_limit": 2.0} and out["enabled"] == base["enabled"]
    assert out["checkpoint_dir"] == "data/06_models/translation/checkpoints/known_map"
    assert base["methods"]["patch_pix2pix"]["n_epochs"] == 3, "the shared parameters are not changed"


def test_night_localization_tests_the_protocols_test_traversals():
    night = {"night_traversal": "night_1", "day_traversal": "day_2"}
    assert protocols.night_settings(night, Protocol.from_params(KNOWN_MAP))["night_traversal"] == ["night_2"]
    assert protocols.night_settings(night, Protocol.from_params({"name": "unseen_places"})) == night


def test_stacked_tables_carry_the_protocol_first_and_leave_an_absent_protocol_out():
    table = pd.DataFrame({"method": ["clahe"], "aligned_matches": [6.0]})
    out = protocols.stack({"unseen_places": table, "known_map": None})
    assert out.columns.tolist() == ["protocol", "method", "aligned_matches"]
    assert out["protocol"].tolist() == ["unseen_places"]
    with pytest.raises(StageSkipped):
        protocols.stack({"unseen_places": None, "known_map": None})
    assert protocols.collect({"unseen_places": {"a": 1}, "known_map": None}) == {"unseen_places": {"a": 1}}


def test_both_day_targets_in_one_table_and_the_control_verdict_beside_the_maps():
    table = pd.DataFrame({"method": ["clahe", "patch_pix2pix"], "aligned_matches": [7.0, 8.5]})
    control = table.assign(aligned_matches=[7.5, 6.0])
    joined, verdict = protocols.join_day_targets(
        table, {"winner": "patch_pix2pix"}, control, {"winner": "clahe"}
    )
    assert joined.columns[0] == "target"
    assert joined.groupby("target")["aligned_matches"].max().to_dict() == {"control_day": 7.5, "map_day": 8.5}
    assert verdict == {"winner": "patch_pix2pix", "control_day": {"winner": "clahe"}}
    alone, verdict = protocols.join_day_targets(table, {"winner": "x"}, None, None)
    assert set(alone["target"]) == {"map_day"} and "control_day" not in verdict
    with pytest.raises(StageSkipped, match="no test patch"):
        protocols.join_day_targets(None, None, control, {})


def test_same_test_patches_keeps_exactly_the_protocols_test_patches():
    index = pd.DataFrame({"patch_id": ["a", "b", "c"], "split": ["test", "test", "train"]})
    patches = pd.DataFrame({"patch_id": ["b", "c", "d"], "split": ["test", "train", "test"]})
    pairs, kept = protocols.same_test_patches({k: k.upper() for k in "abc"}, index, patches)
    assert kept["patch_id"].tolist() == ["b"] and pairs == {"b": "B"}
