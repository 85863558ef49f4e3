"""Known answers for the map localization table (mapping.evaluate): errors of constructed poses,
which frames count where (no pose: infinite; no truth: left out), a threshold's boundary, and every
interval and paired comparison at the profile's bootstrap and level, computed by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from night_pipeline.evaluation.statistics import (
    MIN_WILCOXON_GROUPS,
    Resampling,
    cluster_wilson_interval,
    group_wilcoxon_p,
    grouped_bootstrap_interval,
    paired_share_interval,
)
from night_pipeline.mapping.evaluate import (
    POSE,
    cumulative_error_figure,
    per_frame_errors,
    pose_error_columns,
    summarise_localization,
)

IDENTITY = [1.0, 0.0, 0.0, 0.0]


def test_errors_of_constructed_poses_no_pose_infinite_no_truth_unknown():
    """Four rows: posed with truth (0.3 m off, a 90° turn), posed without truth, failed with truth,
    failed without truth."""
    turned = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]
    pred = pd.DataFrame(
        [[0.3, 0, 0, *turned], [1, 1, 1, *IDENTITY], [np.nan] * 7, [np.nan] * 7],
        columns=[f"pred_{c}" for c in POSE],
        index=[7, 8, 9, 10],
    )
    truth = pd.DataFrame(
        [[0, 0, 0, *IDENTITY], [np.nan] * 7, [0, 0, 0, *IDENTITY], [np.nan] * 7],
        columns=POSE,
        index=[7, 8, 9, 10],
    )
    errors = pose_error_columns(pred, truth)
    assert errors.index.tolist() == [7, 8, 9, 10]
    assert errors["translation_error_m"].iloc[0] == pytest.approx(0.3)
    assert errors["rotation_error_deg"].iloc[0] == pytest.approx(90.0)
    assert np.isnan(errors.iloc[1]).all()
    assert np.isinf(errors.iloc[2]).all() and np.isinf(errors.iloc[3]).all()


def _records(rows) -> pd.DataFrame:
    """Localization records: (frame, input, retrieval, x error in metres, or None: failed)."""
    out = []
    for fid, name, retrieval, dx in rows:
        pose = [np.nan] * 7 if dx is None else [dx, 0.0, 0.0, *IDENTITY]
        out.append(
            {
                "frame_id": fid,
                "features": "sift",
                "input": name,
                "retrieval": retrieval,
                "status": "failed" if dx is None else "localized",
                "reason": "too_few_inliers" if dx is None else None,
                **{f"pred_{c}": v for c, v in zip(POSE, pose, strict=True)},
                # hloc's fallback: the top retrieved map frame's pose, 1 m off
                **{f"fallback_{c}": v for c, v in zip(POSE, [1.0, 0.0, 0.0, *IDENTITY], strict=True)},
            }
        )
    return pd.DataFrame(out)


def _frames(n: int, places: int, traversal="night_1", truth=True) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "frame_id": [f"{traversal}_{i}" for i in range(n)],
            "traversal": traversal,
            "condition": "night",
            "place_id": [f"P{i % places}" for i in range(n)],
            **{c: (0.0 if truth else np.nan) for c in ["x", "y", "z", "qx", "qy", "qz"]},
            "qw": 1.0 if truth else np.nan,
        }
    )


def test_the_per_frame_table_leads_with_its_keys_and_marks_the_queries_with_truth():
    frames = pd.concat([_frames(2, 1), _frames(2, 1, "bench", truth=False)], ignore_index=True)
    records = _records(
        [
            ("night_1_0", "a", "global", 0.1),
            ("night_1_1", "a", "global", None),
            ("bench_0", "a", "global", 0.2),
            ("bench_1", "a", "global", None),
        ]
    )
    table = per_frame_errors(records.iloc[::-1].reset_index(drop=True), frames)
    assert table.columns[:9].tolist() == [
        "frame_id",
        "traversal",
        "condition",
        "place_id",
        "features",
        "input",
        "retrieval",
        "status",
        "reason",
    ]
    table = table.set_index("frame_id")
    assert table["has_truth"].to_dict() == {
        "bench_1": False,
        "bench_0": False,
        "night_1_1": True,
        "night_1_0": True,
    }
    assert table.loc["night_1_0", "translation_error_m"] == pytest.approx(0.1)
    assert np.isinf(table.loc["night_1_1", "translation_error_m"])
    assert np.isnan(table.loc["bench_0", "translation_error_m"]) and np.isinf(
        table.loc["bench_1", "translation_error_m"]
    )
    with pytest.raises(pd.errors.MergeError):  # a frame listed twice cannot be joined to one truth
        per_frame_errors(records, pd.concat([frames, frames.iloc[:1]]))


def test_a_threshold_includes_its_boundary():
    frames = _frames(3, 3)
    per_frame = per_frame_errors(
        _records(
            [
                ("night_1_0", "a", "global", 0.5),
                ("night_1_1", "a", "global", 0.25),
                ("night_1_2", "a", "global", 0.5000001),
            ]
        ),
        frames,
    )
    row = summarise_localization(per_frame, thresholds=[[0.25, 2.0], [0.5, 5.0]]).iloc[0]
    assert (row["within_0.25m_2deg"], row["within_0.5m_5deg"]) == pytest.approx((1 / 3, 2 / 3))
    turned = per_frame.assign(rotation_error_deg=[2.0, 2.0, 2.0], translation_error_m=[0.1, 0.1, 0.1])
    row = summarise_localization(turned, thresholds=[[0.25, 2.0]]).iloc[0]
    assert row["within_0.25m_2deg"] == 1.0


def _study() -> pd.DataFrame:
    """24 night frames at 8 places (a Wilcoxon p needs 6), inputs 'night as is' and 'night → clahe',
    two retrievals with different outcomes, and 3 frames CLAHE has no image of; plus 4 benchmark
    queries without truth that must change nothing."""
    rng = np.random.default_rng(6)
    frames = pd.concat([_frames(24, 8), _frames(4, 2, "bench", truth=False)], ignore_index=True)
    frames["traversal"] = "night_1"  # the benchmark's queries among them
    rows = []
    for retrieval, p_ok in (("global", 0.5), ("oracle", 0.8)):
        for fid in frames["frame_id"]:
            for name in ("night as is", "night → clahe"):
                ok = rng.random() < (p_ok if name == "night → clahe" else p_ok / 2)
                rows.append((fid, name, retrieval, float(rng.uniform(0.0, 0.6)) if ok else None))
    records = _records(rows)
    cut = (records["input"] == "night → clahe") & records["frame_id"].isin(
        ["night_1_0", "night_1_5", "night_1_9"]
    )
    records.loc[cut, "reason"] = "input_not_converted"
    records.loc[cut, [f"pred_{c}" for c in POSE]] = np.nan
    records.loc[cut, "status"] = "failed"
    return per_frame_errors(records, frames)


def test_every_interval_is_the_profiles_bootstrap_and_level_by_place():
    per_frame = _study()
    settings = {"n_boot": 37, "confidence": 0.9, "seed": 5}
    table = summarise_localization(
        per_frame,
        thresholds=[[0.25, 2.0], [0.5, 5.0]],
        references=["night as is"],
        comparison_threshold=[0.5, 5.0],
        **settings,
    ).set_index(["retrieval", "input"])
    resampling = Resampling(37, 0.9, 5)
    for (retrieval, name), row in table.iterrows():
        g = per_frame[
            (per_frame["retrieval"] == retrieval) & (per_frame["input"] == name) & per_frame["has_truth"]
        ]
        everything = per_frame[(per_frame["retrieval"] == retrieval) & (per_frame["input"] == name)]
        assert (row["frames"], row["with_truth"], row["places"]) == (28, 24, 8)
        assert row["images"] == 28 - (3 if name == "night → clahe" else 0)
        assert row["localized"] == int((everything["status"] == "localized").sum())
        assert row["failures"] == 28 - row["localized"]
        assert row["failures_input_not_converted"] == (3 if name == "night → clahe" else 0)
        assert row["failures_no_gps_fix"] == 0
        for col, short in (("translation_error_m", "translation_m"), ("rotation_error_deg", "rotation_deg")):
            hand = grouped_bootstrap_interval(
                g[col].to_numpy(), g["place_id"].to_numpy(), np.median, resampling
            )
            got = (row[f"median_{short}"], row[f"median_{short}_lo"], row[f"median_{short}_hi"])
            assert got == pytest.approx(hand), (retrieval, name, col)
        for m, d in ((0.25, 2.0), (0.5, 5.0)):
            ok = ((g["translation_error_m"] <= m) & (g["rotation_error_deg"] <= d)).to_numpy(float)
            label = f"within_{m:g}m_{d:g}deg"
            hand = cluster_wilson_interval(ok, g["place_id"].to_numpy(), 0.9)
            assert (row[label], row[f"{label}_lo"], row[f"{label}_hi"]) == pytest.approx(hand)
        # the paired comparison against 'night as is': same retrieval, same frames with truth
        ref = (
            per_frame[
                (per_frame["retrieval"] == retrieval)
                & (per_frame["input"] == "night as is")
                & per_frame["has_truth"]
            ]
            .set_index("frame_id")
            .loc[g["frame_id"]]
        )
        ok = ((g["translation_error_m"] <= 0.5) & (g["rotation_error_deg"] <= 5.0)).to_numpy(float)
        ok_ref = ((ref["translation_error_m"] <= 0.5) & (ref["rotation_error_deg"] <= 5.0)).to_numpy(float)
        places = g["place_id"].to_numpy()
        hand = paired_share_interval(ok, ok_ref, places, 0.9)
        got = (row["vs_night_as_is_difference"], row["vs_night_as_is_lo"], row["vs_night_as_is_hi"])
        assert got == pytest.approx(hand), (retrieval, name)
        p = group_wilcoxon_p(ok - ok_ref, places, MIN_WILCOXON_GROUPS)
        assert row["vs_night_as_is_wilcoxon_p"] == pytest.approx(p, nan_ok=True)
        assert np.isfinite(p) or name == "night as is", "8 places: a defined p"  # its own reference: 0
    assert (
        table.loc[("global", "night → clahe"), "vs_night_as_is_difference"]
        != table.loc[("oracle", "night → clahe"), "vs_night_as_is_difference"]
    ), "each retrieval compared within itself"


def test_the_library_defaults_are_the_profiles_values():
    """Without bootstrap settings: 1,000 resamples, 95 %, seed 0 (conf/base's); each changed
    moves the medians' intervals (40 frames at 10 places, all localized)."""
    rng = np.random.default_rng(9)
    records = _records([(f"night_1_{i}", "a", "global", float(rng.uniform(0, 1))) for i in range(40)])
    per_frame = per_frame_errors(records, _frames(40, 10))
    table = summarise_localization(per_frame, thresholds=[[0.5, 5.0]])
    explicit = summarise_localization(
        per_frame, thresholds=[[0.5, 5.0]], n_boot=1000, confidence=0.95, seed=0
    )
    pd.testing.assert_frame_equal(table, explicit)
    assert table.columns[:4].tolist() == ["features", "traversal", "retrieval", "input"]
    assert table[["features", "traversal", "retrieval", "input"]].iloc[0].tolist() == [
        "sift",
        "night_1",
        "global",
        "a",
    ]
    medians = ["median_translation_m_lo", "median_translation_m_hi"]
    for changed in ({"n_boot": 500}, {"seed": 1}, {"confidence": 0.9}):
        other = summarise_localization(per_frame, thresholds=[[0.5, 5.0]], **changed)
        assert not np.allclose(other[medians].to_numpy(float), explicit[medians].to_numpy(float)), changed
    with pytest.raises(Exception, match="map_localization.evaluation"):
        summarise_localization(per_frame, thresholds=[[0.5, 5.0]], n_bot=5)


def test_the_cumulative_figure_is_the_share_within_each_error():
    per_frame = _study()
    figure = cumulative_error_figure(per_frame, retrieval="oracle", max_error_m=10.0)
    (axis,) = [a for a in figure.axes if a.get_title().startswith("night_1")]
    assert axis.get_title() == "night_1 (oracle retrieval)" and axis.get_xscale() == "log"
    lines = {line.get_label(): line for line in axis.get_lines()}
    assert set(lines) == {"night as is", "night → clahe"}
    for name, line in lines.items():
        err = per_frame[
            (per_frame["retrieval"] == "oracle")
            & (per_frame["input"] == name)
            & (per_frame["traversal"] == "night_1")
        ]["translation_error_m"].to_numpy()
        x, y = line.get_data()
        assert x[0] == pytest.approx(0.01) and x[-1] == pytest.approx(10.0) and len(x) == 200
        np.testing.assert_allclose(y, [(err <= v).sum() / len(err) for v in x])
    assert len(figure.axes) == 1 and figure.axes[0].get_ylabel() == "share of frames within"
