import numpy as np
import pandas as pd
import pytest
from tests.support import stage_plan_running_all

from night_pipeline.localization.night import COMMON
from night_pipeline.pipelines.localization.nodes import select_pose_frames, train_pose_models_ut
from night_pipeline.pipelines.night_localization.nodes import AS_IS, DAY, evaluate_night_localization
from night_pipeline.pipelines.night_localization.pipeline import create_pipeline

PLAN = stage_plan_running_all()


def _night(models, converted, frame_index, stats, params):
    """The node with its blocks taken from the flat test parameters."""
    return evaluate_night_localization(
        models, converted, frame_index, stats, params, params, params["night"], params["image_root"]
    )


@pytest.fixture(scope="module")
def models(toy, params):
    frames = select_pose_frames(toy["frame_index"], toy["mask_stats"], PLAN, params)
    return train_pose_models_ut(frames, toy["masks"], toy["channel_statistics"], params, params["image_root"])


def _converted(toy):
    night = toy["frame_index"][toy["frame_index"]["traversal"] == "night_1"]
    out = {}
    for i, fid in enumerate(night["frame_id"]):
        img = np.asarray(toy["masks"][fid] * 0 + 200, np.uint8)  # any image of the frame's size
        out[f"brighten/{fid}"] = lambda img=img: img
        if i % 2 == 0:
            out[f"colour/{fid}"] = np.repeat(img[..., None], 3, axis=2)  # a 3-channel method
    return out


def test_night_localization_table(toy, params, models):
    table, errors = _night(models, _converted(toy), toy["frame_index"], toy["channel_statistics"], params)
    assert table["input"].tolist() == [AS_IS, "night → brighten", "night → colour", DAY]
    # every row on the 3 frames both methods converted; brighten's own 6 beside
    assert table["frames"].tolist() == [3, 3, 3, 3]
    assert (table["frame_set"] == COMMON).all()
    assert table.set_index("input")["own_frames"].dropna().to_dict() == {
        "night → brighten": 6,
        "night → colour": 3,
    }
    for col in ("within_0.25m_2deg", "within_0.5m_5deg", "within_5m_10deg"):
        assert table[col].between(0, 1).all()
    assert (table["median_translation_m_lo"] <= table["median_translation_m"]).all()
    assert set(errors["input"]) == set(table["input"])
    assert errors.groupby("input")["frame_id"].size().to_dict() == {
        AS_IS: 3,
        "night → brighten": 6,
        "night → colour": 3,
        DAY: 3,
    }
    assert (errors.loc[errors["input"] == DAY, "traversal"] == "day_2").all()
    # the converted frames are what the model saw: one constant image gives one pose for every
    # frame, unlike the night frames themselves
    pred = [f"pred_{c}" for c in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    brightened = errors.loc[errors["input"] == "night → brighten", pred].to_numpy()
    as_is = errors.loc[errors["input"] == AS_IS, pred].to_numpy()
    assert np.ptp(brightened, axis=0).max() < 1e-4 < np.ptp(as_is, axis=0).max()


def test_converted_frames_of_another_night_traversal_are_left_out(toy, params, models):
    converted = _converted(toy)
    other = {k.replace("/", "/x", 1): v for k, v in converted.items()}
    fi = toy["frame_index"]
    night_2 = fi[fi["traversal"] == "night_1"].assign(traversal="night_2")
    night_2["frame_id"] = "x" + night_2["frame_id"]
    both = pd.concat([fi, night_2], ignore_index=True)
    stats = toy["channel_statistics"]
    table, _ = _night(models, {**converted, **other}, both, stats, params)
    assert table.set_index("input")["own_frames"].to_dict()["night → brighten"] == 6
    ghost = {**converted, "brighten/ghost": next(iter(converted.values()))}
    with pytest.raises(ValueError, match="1 frame\\(s\\) not in frame_index, e.g. \\['ghost'\\]"):
        _night(models, ghost, fi, stats, params)
    with pytest.raises(ValueError, match="no frame of night traversal 'night_1'"):
        _night(models, other, both, toy["channel_statistics"], params)


def test_a_protocol_by_traversal_tests_its_test_drive(toy, params, models):
    converted = _converted(toy)
    fi = toy["frame_index"]
    night_2 = fi[fi["traversal"] == "night_1"].assign(traversal="night_2")
    night_2["frame_id"] = "x" + night_2["frame_id"]
    both = pd.concat([fi, night_2], ignore_index=True)
    on_night_2 = {k.replace("/", "/x", 1): v for k, v in converted.items() if k.startswith("brighten/")}
    known_map = {
        "name": "known_map",
        "split": "by_traversal",
        "train_traversals": ["night_1"],
        "test_traversals": ["night_2"],
    }
    table, errors = evaluate_night_localization(
        models,
        {**converted, **on_night_2},
        both,
        toy["channel_statistics"],
        params,
        params,
        params["night"],
        params["image_root"],
        known_map,
    )
    assert table["input"].tolist() == [AS_IS, "night → brighten", DAY], "colour converted night_1 only"
    assert set(table["night_traversal"]) == {"night_2"}
    assert errors.loc[errors["input"] != DAY, "frame_id"].str.startswith("x").all()


def test_night_localization_without_conversions_and_bad_keys(toy, params, models):
    table, _ = _night(models, {}, toy["frame_index"], toy["channel_statistics"], params)
    assert table["input"].tolist() == [AS_IS, DAY]
    with pytest.raises(ValueError, match="<method>/<frame_id>"):
        _night(
            models, {"nomethod": np.zeros((40, 48))}, toy["frame_index"], toy["channel_statistics"], params
        )
    with pytest.raises(ValueError, match="absent from converted_frames"):
        _night(
            models,
            _converted(toy),
            toy["frame_index"],
            toy["channel_statistics"],
            {**params, "night": {**params["night"], "methods": ["todaygan"]}},
        )


def test_the_pipeline_reads_each_protocols_converted_frames_and_stacks_the_tables():
    nodes = {n.name: n for n in create_pipeline().nodes}
    for protocol in ("unseen_places", "known_map"):
        node = nodes[f"{protocol}.evaluate_night_localization"]
        assert set(node.inputs) == {
            "pose_models_ut",
            f"{protocol}.converted_frames",
            "frame_index",
            "channel_statistics",
            "params:localization.regressor",
            "params:localization.evaluation",
            "params:localization.night",
            "params:localization.image_root",
            f"params:protocols.{protocol}",
        }
    assert set(nodes["stack_night_localizations"].inputs) == {
        "unseen_places.night_localization",
        "known_map.night_localization",
    }
    assert nodes["stack_night_localizations"].outputs == ["night_localization"]


def test_every_row_is_on_the_frames_every_method_converted(toy, params, models):
    """Known answer: method A converted night frames {1, 2, 3}, B {1, 2}: every row (as is, A, B,
    the day's nearest places) on {1, 2}, A's own 3 frames beside as own_*."""
    f1, f2, f3 = toy["frame_index"].loc[toy["frame_index"]["traversal"] == "night_1", "frame_id"].iloc[:3]
    img = np.asarray(toy["masks"][f1] * 0 + 120, np.uint8)
    converted = {f"A/{f}": img for f in (f1, f2, f3)} | {f"B/{f}": img for f in (f1, f2)}
    table, errors = _night(models, converted, toy["frame_index"], toy["channel_statistics"], params)
    assert table["input"].tolist() == [AS_IS, "night → A", "night → B", DAY]
    assert table["frames"].tolist() == [2, 2, 2, 2]
    assert table.set_index("input")["own_frames"].dropna().to_dict() == {"night → A": 3, "night → B": 2}
    night = errors[errors["input"] != DAY]
    common = night[night["in_common_frames"]]
    assert common.groupby("input")["frame_id"].apply(set).to_dict() == {
        AS_IS: {f1, f2},
        "night → A": {f1, f2},
        "night → B": {f1, f2},
    }
    assert set(night.loc[~night["in_common_frames"], "frame_id"]) == {f3}
    # the row's figures are the common frames' errors, A's own_* its 3 frames' errors
    medians = common.groupby("input")["translation_error_m"].median()
    rows = table.set_index("input")
    assert np.allclose(rows.loc[medians.index, "median_translation_m"], medians)
    a = errors[errors["input"] == "night → A"]["translation_error_m"]
    assert rows.loc["night → A", "own_median_translation_m"] == pytest.approx(a.median())
    with pytest.raises(ValueError, match="converted by every method \\['A', 'B'\\]"):
        _night(
            models, {f"A/{f1}": img, f"B/{f2}": img}, toy["frame_index"], toy["channel_statistics"], params
        )
