"""Do the tables' nominal 95 % intervals cover 95 % of the time, at the profiles' sizes?

Outcomes are simulated as the pipeline's are drawn: a few test places (or signs), each with
several frames (patches) whose outcomes go together. A probit model gives every place its own
latent effect (sd 0.5 or 1.0: an intra-place correlation of 0.2 or 0.5) on top of the share's
quantile, and frames their own noise; for paired comparisons both inputs share the place effect
and half of the frame noise (one frame is hard for both), with a smaller effect of their own per
place. The true share (difference) is the model's marginal one. The numbers of places, frames per
place and signs come from conf/base and conf/quality, so a profile that shrinks is checked at its
new size.

Measured with this model (2,000 replicates; the issue's 0.78 / 0.87-0.89 is the first column):
the percentile bootstrap by place covers 0.61-0.84 (mean 0.75) at 4 places, 0.78-0.92 at 8,
0.86-0.94 at 24; the CR1 t interval misses near a share of 0.1 or 0.95 (0.63-0.96 at 4); the
cluster Wilson interval (design effect, t_{G-1}), which the shares use, covers 0.97-1.00 at 4,
0.95-0.99 at 8 and 0.94-0.96 at 24. Paired shares at 4 places: percentile 0.78-0.84, t 0.89-0.98,
MOVER alone 0.91-1.00, their hull (used) 0.96-0.99 (>= 0.95 at 8 and 24). Paired counts by sign
(the matching table's paired_interval_clear_of_zero) at 10-21 signs with per-sign differences as
skewed as an exponential's: percentile 0.88-0.89, t 0.91, bootstrap-t (used) 0.94.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy import stats

from night_pipeline.evaluation.statistics import (
    Resampling,
    bootstrap_t_from_sums,
    cluster_t_from_sums,
    cluster_wilson_from_sums,
    cluster_wilson_interval,
    grouped_bootstrap_ci,
    grouped_bootstrap_t_ci,
    paired_comparison,
    paired_share_from_sums,
    paired_share_interval,
)

CONF = Path(__file__).resolve().parents[2] / "conf"
REPLICATES = 2000
LEVEL = 0.95
FLOOR = 0.93
SHARES = [0.1, 0.3, 0.5, 0.8, 0.95]
PAIRS = [(0.7, 0.6), (0.8, 0.1), (0.5, 0.5), (0.95, 0.7), (0.3, 0.1)]
PLACE_SD = [(0.5, 0.3), (1.0, 0.5)]  # shared place effect, each input's own per place


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _params(profile: str) -> dict:
    merged: dict = {}
    for env in ["base"] if profile == "base" else ["base", profile]:
        for f in sorted((CONF / env).glob("parameters_*.yml")):
            merged = _merge(merged, yaml.safe_load(f.read_text()) or {})
    return merged


def _design(profile: str) -> dict:
    """Test places, query frames per place (the sparsest night traversal at the stride), test
    signs and patches per sign of a profile, from its parameters."""
    p = _params(profile)
    route = float(p["synthetic"]["world"]["route_length_m"])
    split = p["annotation"]["split"]
    place = float(split["place_length_m"])
    test_share = float(split["fractions"]["test"]) / sum(float(v) for v in split["fractions"].values())
    stride = int(p["map_localization"]["run"]["queries"]["stride"])
    night = [t for t in p["synthetic"]["traversals"] if t["condition"] == "night"]
    spacing = min(float(t["speed_mps"]) * float(t["frame_interval_s"]) for t in night)
    frames = max(1, int(place / spacing) // stride)
    signs = route / float(np.mean(p["synthetic"]["world"]["sign_spacing_m"]))
    out = {
        "unseen_places": (round(route / place * test_share), frames),
        "signs": (round(signs * test_share), 6),
    }
    if len(night) >= 2:  # known map: every place of the test night drive
        per_sign = int(p["protocols"]["known_map"]["test_patches_per_sign"])
        out["known_map"] = (round(route / place), frames)
        out["known_map_signs"] = (round(signs), per_sign)
    return out


DESIGNS = {profile: _design(profile) for profile in ("base", "quality")}
PLACE_CASES = [
    pytest.param(*DESIGNS[prof][key], id=f"{prof}-{key}-{DESIGNS[prof][key][0]}x{DESIGNS[prof][key][1]}")
    for prof in DESIGNS
    for key in ("unseen_places", "known_map")
    if key in DESIGNS[prof]
]
SIGN_CASES = [
    pytest.param(*DESIGNS[prof][key], id=f"{prof}-{key}-{DESIGNS[prof][key][0]}x{DESIGNS[prof][key][1]}")
    for prof in DESIGNS
    for key in ("signs", "known_map_signs")
    if key in DESIGNS[prof]
]


def _shares(rng, places, frames, p, sd):
    """Successes (R, places, frames) with marginal share ``p``."""
    mu = stats.norm.ppf(p) * np.sqrt(1 + sd**2)
    u = rng.normal(0, sd, (REPLICATES, places, 1))
    return (mu + u + rng.normal(0, 1, (REPLICATES, places, frames)) > 0).astype(float)


def _pairs(rng, size, shares, spread):
    """Two inputs' successes on the same frames (R, places, frames) with marginal ``shares``;
    ``size``: (places, frames); ``spread``: (shared place sd, each input's own place sd)."""
    (places, frames), (pa, pb), (sd, own) = size, shares, spread
    scale = np.sqrt(1 + sd**2 + own**2)
    shape = (REPLICATES, places, frames)
    u = rng.normal(0, sd, (REPLICATES, places, 1))
    common = rng.normal(0, 1, shape)
    out = []
    for p in (pa, pb):
        own_place = rng.normal(0, own, (REPLICATES, places, 1))
        noise = np.sqrt(0.5) * common + np.sqrt(0.5) * rng.normal(0, 1, shape)
        out.append((stats.norm.ppf(p) * scale + u + own_place + noise > 0).astype(float))
    return out


def _covered(lo, hi, truth) -> float:
    return float(np.mean((lo <= truth) & (truth <= hi)))


def _percentile_coverage(rng, y, truth, n_boot=1000) -> float:
    """The old design: grouped_bootstrap_ci's percentile interval, vectorised (same draws shape)."""
    sums = y.sum(-1)
    r, g = sums.shape
    picks = rng.integers(0, g, (r, n_boot, g))
    means = np.take_along_axis(np.broadcast_to(sums[:, None, :], picks.shape), picks, -1).sum(-1)
    means = means / y[0].size
    alpha = (1 - LEVEL) / 2
    return _covered(np.quantile(means, alpha, axis=1), np.quantile(means, 1 - alpha, axis=1), truth)


@pytest.mark.parametrize(("places", "frames"), PLACE_CASES)
def test_the_share_interval_covers_place_clustered_successes(places, frames):
    rng = np.random.default_rng(31)
    counts = np.full((REPLICATES, places), float(frames))
    worst = {}
    for p in SHARES:
        for sd, _ in PLACE_SD:
            y = _shares(rng, places, frames, p, sd)
            _, lo, hi = cluster_wilson_from_sums(y.sum(-1), counts, LEVEL)
            worst[(p, sd)] = _covered(lo, hi, p)
    assert min(worst.values()) >= FLOOR, worst


@pytest.mark.parametrize(("places", "frames"), PLACE_CASES)
def test_the_paired_share_interval_covers_place_clustered_differences(places, frames):
    rng = np.random.default_rng(32)
    counts = np.full((REPLICATES, places), float(frames))
    cover = {}
    for pa, pb in PAIRS:
        for sd, own in PLACE_SD:
            a, b = _pairs(rng, (places, frames), (pa, pb), (sd, own))
            _, lo, hi = paired_share_from_sums(a.sum(-1), b.sum(-1), counts, LEVEL)
            cover[(pa, pb, sd)] = _covered(lo, hi, pa - pb)
    assert min(cover.values()) >= FLOOR, cover


@pytest.mark.parametrize(("signs", "patches"), SIGN_CASES)
def test_the_matching_tables_paired_interval_covers_sign_clustered_differences(signs, patches):
    """The mean paired difference of verified counts by sign (``paired_comparison``, behind the
    verdict's ``paired_interval_clear_of_zero``): per-sign differences skewed as an exponential's
    (skewness 2) or a gamma's of shape 4 (skewness 1), patch noise exponential; true mean 0."""
    rng = np.random.default_rng(33)
    replicates, chunk = 1000, 100
    counts = np.full((chunk, signs), float(patches))
    cover = {}
    for shape in (1.0, 4.0):
        hits = 0
        for _ in range(replicates // chunk):
            per_sign = rng.gamma(shape, 3.0 / np.sqrt(shape), (chunk, signs, 1)) - 3.0 * np.sqrt(shape)
            d = per_sign + rng.exponential(2.0, (chunk, signs, patches)) - 2.0
            _, lo, hi = bootstrap_t_from_sums(d.sum(-1), counts, Resampling(999, LEVEL), rng)
            hits += int(((lo <= 0) & (0 <= hi)).sum())
        cover[shape] = hits / replicates
    assert min(cover.values()) >= FLOOR, cover


def test_the_percentile_bootstrap_over_four_places_is_what_failed():
    """The issue's measurement, kept as the reason for the design: at conf/base's 4 places the
    percentile bootstrap by place covers far less than 95 % (0.78 on average here), the t
    interval at the same sizes is not enough near a share of 0.1 or 0.95, the cluster Wilson
    interval is."""
    places, frames = DESIGNS["base"]["unseen_places"]
    assert places == 4
    rng = np.random.default_rng(34)
    counts = np.full((REPLICATES, places), float(frames))
    percentile, t, wilson = [], [], []
    for p in SHARES:
        y = _shares(rng, places, frames, p, 1.0)
        percentile.append(_percentile_coverage(rng, y, p))
        t.append(_covered(*cluster_t_from_sums(y.sum(-1), counts, LEVEL)[1:], p))
        wilson.append(_covered(*cluster_wilson_from_sums(y.sum(-1), counts, LEVEL)[1:], p))
    assert max(percentile) < 0.88 and np.mean(percentile) < 0.82
    assert min(t) < FLOOR
    assert min(wilson) >= FLOOR


def test_the_vectorised_cores_are_what_the_tables_call():
    """The public one-sample functions (what mapping.evaluate and evaluation.scoring call) give
    the cores' answers, with unequal places."""
    rng = np.random.default_rng(35)
    places = np.repeat(["p3", "p1", "p2", "p0", "p4"], [7, 3, 5, 6, 2])
    a = (rng.random(len(places)) < 0.6).astype(float)
    b = (rng.random(len(places)) < 0.4).astype(float)
    labels, inverse = np.unique(places, return_inverse=True)
    counts = np.bincount(inverse).astype(float)
    sa, sb = np.bincount(inverse, a), np.bincount(inverse, b)
    assert cluster_wilson_interval(a, places) == pytest.approx(
        tuple(float(v) for v in cluster_wilson_from_sums(sa, counts))
    )
    assert paired_share_interval(a, b, places) == pytest.approx(
        tuple(float(v) for v in paired_share_from_sums(sa, sb, counts))
    )
    diff = a - b
    resampling = Resampling(500, 0.95, 4)
    core = tuple(float(v) for v in bootstrap_t_from_sums(sa - sb, counts, resampling))
    assert grouped_bootstrap_t_ci(diff, places, resampling) == pytest.approx(core)
    out = paired_comparison(pd.Series(a), pd.Series(b), pd.Series(places), resampling)
    assert (out["mean_difference"], out["ci_low"], out["ci_high"]) == pytest.approx(core)
    # the bootstrap-t is wider than the percentile interval on the same draws at 5 places
    _, plo, phi = grouped_bootstrap_ci(diff, places, resampling)
    assert core[2] - core[1] > phi - plo
