import numpy as np
import pytest

from night_pipeline.evaluation.statistics import Resampling
from night_pipeline.geometry import camera_rotation, rotation_to_quaternion
from night_pipeline.localization.errors import pose_errors, share_within, translation_error
from night_pipeline.localization.stats import bootstrap_interval, summarise_errors
from night_pipeline.masking.masks import fraction_bin, fraction_histogram


def test_errors_on_known_poses():
    q0 = rotation_to_quaternion(camera_rotation(0.0))
    q30 = rotation_to_quaternion(camera_rotation(np.radians(30.0)))
    pred = np.array([[3.0, 4.0, 0.0, *q30], [1.0, 1.0, 1.0, *(-q0)]])
    truth = np.array([[0.0, 0.0, 0.0, *q0], [1.0, 1.0, 1.0, *q0]])
    t, r = pose_errors(pred, truth)
    np.testing.assert_allclose(t, [5.0, 0.0])
    np.testing.assert_allclose(r, [30.0, 0.0], atol=1e-5)
    assert translation_error(np.array([[0, 0, 0]]), np.array([[0, 0, 2]]))[0] == 2.0


def test_share_within_thresholds():
    shares = share_within(np.array([0.1, 0.4, 3.0, 9.0]), np.array([1.0, 1.0, 9.0, 1.0]))
    assert shares == {"within_0.25m_2deg": 0.25, "within_0.5m_5deg": 0.5, "within_5m_10deg": 0.75}


def test_binning_of_masked_fractions():
    assert [fraction_bin(f) for f in (0.0, 0.049, 0.05, 0.2, 0.35, 1.0)] == [
        "0-5%",
        "0-5%",
        "5-15%",
        "15-35%",
        ">35%",
        ">35%",
    ]
    assert fraction_histogram([0.01, 0.1, 0.1, 0.5]) == {"0-5%": 1, "5-15%": 2, "15-35%": 0, ">35%": 1}
    with pytest.raises(ValueError):
        fraction_bin(1.5)


def test_bootstrap_interval_brackets_the_median():
    v = np.random.default_rng(0).normal(10.0, 1.0, 400)
    lo, hi = bootstrap_interval(v, np.median, Resampling(500, seed=1))
    assert lo < np.median(v) < hi and hi - lo < 0.5
    s = summarise_errors(v, v / 10, Resampling(100))
    assert s["median_translation_m_lo"] <= s["median_translation_m"] <= s["median_translation_m_hi"]
    assert s["frames"] == 400
