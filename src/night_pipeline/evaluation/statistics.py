"""Intervals and tests that respect how the test patches were drawn: a few physical signs (or
places), each seen in several frames. Resampling patches as if independent would make intervals
too narrow, so the bootstrap resamples *signs* (groups) with replacement; with as few groups as
the profiles have (4 to 24 places, 10 to 63 signs) a percentile bootstrap is still too narrow, so
shares use a cluster Wilson interval, paired shares the hull of a cluster t and a MOVER interval,
and paired means a studentized bootstrap, each checked by simulation at the profiles' sizes
(``tests/evaluation/test_interval_coverage.py``). The comparisons a table makes are fixed in
advance (:func:`planned_comparisons`)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class Resampling:
    """A bootstrap: ``n_boot`` resamples, a ``level`` interval (0.95: the 2.5-97.5 percentiles),
    the generator's ``seed``."""

    n_boot: int = 2000
    level: float = 0.95
    seed: int = 0


def grouped_bootstrap_ci(
    values: np.ndarray,
    groups: np.ndarray,
    resampling: Resampling = Resampling(),  # noqa: B008  (frozen)
) -> tuple[float, float, float]:
    """Mean of ``values`` and its bootstrap interval resampling whole ``groups``."""
    values = np.asarray(values, float)
    groups = np.asarray(groups)
    if len(values) == 0:
        return float("nan"), float("nan"), float("nan")
    labels, inverse = np.unique(groups, return_inverse=True)
    sums = np.bincount(inverse, weights=values, minlength=len(labels))
    counts = np.bincount(inverse, minlength=len(labels)).astype(float)
    rng = np.random.default_rng(resampling.seed)
    picks = rng.integers(0, len(labels), size=(int(resampling.n_boot), len(labels)))
    means = sums[picks].sum(1) / counts[picks].sum(1)
    alpha = (1 - resampling.level) / 2
    lo, hi = np.quantile(means, [alpha, 1 - alpha])
    return float(values.mean()), float(lo), float(hi)


def paired_comparison(
    proposed: pd.Series,
    other: pd.Series,
    groups: pd.Series,
    resampling: Resampling = Resampling(),  # noqa: B008
) -> dict[str, float]:
    """Proposed minus other on the same patches: the mean difference with its studentized
    bootstrap interval resampling groups (:func:`grouped_bootstrap_t_ci`; the percentile interval
    covered 0.84-0.90 of simulated differences at 10-21 signs), and a Wilcoxon signed-rank test
    on per-group mean differences (the groups, not the patches, are the independent units)."""
    diff = (proposed - other).to_numpy(float)
    mean, lo, hi = grouped_bootstrap_t_ci(diff, groups.to_numpy(), resampling)
    return {
        "mean_difference": mean,
        "ci_low": lo,
        "ci_high": hi,
        "groups": int(pd.Series(groups).nunique()),
        "wilcoxon_p": group_wilcoxon_p(diff, groups.to_numpy()),
    }


def grouped_bootstrap_interval(
    values: np.ndarray,
    groups: np.ndarray,
    statistic=np.median,
    resampling: Resampling = Resampling(),  # noqa: B008
) -> tuple[float, float, float]:
    """``statistic`` of ``values`` (any, e.g. the median) and its percentile bootstrap interval,
    resampling whole ``groups``: each resample pools the values of the groups drawn."""
    values = np.asarray(values, float)
    groups = np.asarray(groups)
    if len(values) == 0:
        return float("nan"), float("nan"), float("nan")
    labels, inverse = np.unique(groups, return_inverse=True)
    members = [values[inverse == g] for g in range(len(labels))]
    rng = np.random.default_rng(resampling.seed)
    stats_ = np.empty(int(resampling.n_boot))
    for b in range(int(resampling.n_boot)):
        picks = rng.integers(0, len(labels), size=len(labels))
        stats_[b] = statistic(np.concatenate([members[p] for p in picks]))
    alpha = (1 - resampling.level) / 2
    # no interpolation: failures are infinite errors, and inf - inf is undefined
    lo, hi = np.quantile(stats_, [alpha, 1 - alpha], method="inverted_cdf")
    return float(statistic(values)), float(lo), float(hi)


def group_sums(values: np.ndarray, groups: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-group sums and counts of ``values`` (groups in sorted label order)."""
    _, inverse = np.unique(np.asarray(groups), return_inverse=True)
    values = np.asarray(values, float)
    g = int(inverse.max()) + 1 if len(inverse) else 0
    sums = np.bincount(inverse, weights=values, minlength=g)
    return sums, np.bincount(inverse, minlength=g).astype(float)


@lru_cache(maxsize=64)
def _t_quantile(level: float, df: int) -> float:
    from scipy import stats

    return float(stats.t.ppf(0.5 + level / 2, df))


def cluster_moments(sums: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pooled mean, cluster-robust variance of the mean (CR1: each group's sum of residuals
    squared, scaled by G / (G - 1), over n squared) and per-group residual sums, from per-group
    ``sums`` and ``counts`` of shape (..., G): vectorised over any leading (replicate) axes."""
    sums, counts = np.asarray(sums, float), np.asarray(counts, float)
    g = sums.shape[-1]
    n = counts.sum(-1)
    mean = sums.sum(-1) / n
    resid = sums - counts * mean[..., None]
    var = g / max(g - 1, 1) * (resid**2).sum(-1) / n**2
    return mean, var, resid


def cluster_t_from_sums(sums: np.ndarray, counts: np.ndarray, level: float = 0.95):
    """:func:`cluster_t_interval` from per-group sums and counts (..., G): (mean, low, high)."""
    mean, var, _ = cluster_moments(sums, counts)
    g = np.asarray(sums).shape[-1]
    if g < 2:
        nan = np.full_like(mean, np.nan)
        return mean, nan, nan
    half = _t_quantile(float(level), g - 1) * np.sqrt(var)
    return mean, mean - half, mean + half


def cluster_t_interval(
    values: np.ndarray, groups: np.ndarray, level: float = 0.95
) -> tuple[float, float, float]:
    """Mean of ``values`` and its interval with few independent ``groups``: the cluster-robust
    standard error (CR1) with Student's t at G - 1 degrees of freedom (a percentile bootstrap over
    G groups is too narrow: it has no small-sample factor sqrt(G / (G - 1)) and uses normal, not
    t_{G-1}, tails; at 4 groups its 95 % interval covers about 0.8). NaN below 2 groups."""
    if len(values) == 0:
        return float("nan"), float("nan"), float("nan")
    mean, lo, hi = cluster_t_from_sums(*group_sums(values, groups), level)
    return float(mean), float(lo), float(hi)


def _wilson(share, var, n, z):
    """Wilson's score interval at the effective sample size n / deff, deff the design effect
    (the cluster-robust variance over the binomial one, at least 1)."""
    binomial = np.maximum(share * (1 - share) / n, 1e-12)
    n_eff = n / np.maximum(var / binomial, 1.0)
    centre = (share + z * z / (2 * n_eff)) / (1 + z * z / n_eff)
    half = z * np.sqrt(share * (1 - share) / n_eff + z * z / (4 * n_eff * n_eff)) / (1 + z * z / n_eff)
    return np.maximum(0.0, centre - half), np.minimum(1.0, centre + half)


def cluster_wilson_from_sums(sums: np.ndarray, counts: np.ndarray, level: float = 0.95):
    """:func:`cluster_wilson_interval` from per-group success counts and frame counts (..., G)."""
    share, var, _ = cluster_moments(sums, counts)
    g = np.asarray(sums).shape[-1]
    if g < 2:
        nan = np.full_like(share, np.nan)
        return share, nan, nan
    lo, hi = _wilson(share, var, np.asarray(counts, float).sum(-1), _t_quantile(float(level), g - 1))
    return share, lo, hi


def cluster_wilson_interval(
    successes: np.ndarray, groups: np.ndarray, level: float = 0.95
) -> tuple[float, float, float]:
    """Share of ``successes`` (0/1) and its interval with few independent ``groups``: Wilson's
    score interval at the effective sample size n / deff, the design effect deff (at least 1) the
    cluster-robust variance (CR1) over the binomial one, with Student's t at G - 1 degrees of
    freedom for the normal quantile. It stays inside [0, 1] and does not collapse at a share of
    0 or 1 as a bootstrap does; NaN below 2 groups. Simulated coverage of place-clustered
    successes: 0.97-1.00 at 4 places, 0.95-0.99 at 8, 0.94-0.96 at 24, where the percentile
    bootstrap by place gets 0.61-0.84 at 4 (``tests/evaluation/test_interval_coverage.py``)."""
    if len(successes) == 0:
        return float("nan"), float("nan"), float("nan")
    share, lo, hi = cluster_wilson_from_sums(*group_sums(successes, groups), level)
    return float(share), float(lo), float(hi)


def paired_share_from_sums(sums_a: np.ndarray, sums_b: np.ndarray, counts: np.ndarray, level: float = 0.95):
    """:func:`paired_share_interval` from per-group success counts of both inputs on the same
    frames and the frame counts (..., G): (difference, low, high)."""
    share_a, var_a, res_a = cluster_moments(sums_a, counts)
    share_b, var_b, res_b = cluster_moments(sums_b, counts)
    diff, t_lo, t_hi = cluster_t_from_sums(np.asarray(sums_a, float) - sums_b, counts, level)
    g = np.asarray(counts).shape[-1]
    if g < 2:
        return diff, t_lo, t_hi
    n = np.asarray(counts, float).sum(-1)
    z = _t_quantile(float(level), g - 1)
    lo_a, hi_a = _wilson(share_a, var_a, n, z)
    lo_b, hi_b = _wilson(share_b, var_b, n, z)
    cov = g / (g - 1) * (res_a * res_b).sum(-1) / n**2
    both = (var_a > 0) & (var_b > 0)
    r = np.where(both, cov / np.sqrt(np.where(both, var_a * var_b, 1.0)), 0.0)
    da, ua, db, ub = share_a - lo_a, hi_a - share_a, share_b - lo_b, hi_b - share_b
    m_lo = diff - np.sqrt(np.maximum(da**2 + ub**2 - 2 * r * da * ub, 0.0))
    m_hi = diff + np.sqrt(np.maximum(ua**2 + db**2 - 2 * r * ua * db, 0.0))
    return diff, np.maximum(np.minimum(t_lo, m_lo), -1.0), np.minimum(np.maximum(t_hi, m_hi), 1.0)


def paired_share_interval(
    successes: np.ndarray, reference: np.ndarray, groups: np.ndarray, level: float = 0.95
) -> tuple[float, float, float]:
    """Difference of two shares on the same frames (``successes`` minus ``reference``, 0/1 each)
    and its interval with few independent ``groups``: the hull of the cluster-robust t interval of
    the per-frame differences (:func:`cluster_t_interval`) and Newcombe's MOVER interval built from
    both inputs' :func:`cluster_wilson_interval` with their cluster-level correlation. Each alone
    misses at 4 places where the other holds: t where one share is near 0 or 1 and places differ
    (0.89 for 0.3 vs 0.1), MOVER for close shares whose 4-place correlation is noisy (0.91 for
    0.5 vs 0.5); the hull covers at least 0.94 of simulated place-clustered pairs at 4, 8 and 24
    places (``tests/evaluation/test_interval_coverage.py``). Clipped to [-1, 1]; NaN below 2
    groups."""
    if len(successes) == 0:
        return float("nan"), float("nan"), float("nan")
    _, inverse = np.unique(np.asarray(groups), return_inverse=True)
    g = int(inverse.max()) + 1
    sa = np.bincount(inverse, weights=np.asarray(successes, float), minlength=g)
    sb = np.bincount(inverse, weights=np.asarray(reference, float), minlength=g)
    counts = np.bincount(inverse, minlength=g).astype(float)
    diff, lo, hi = paired_share_from_sums(sa, sb, counts, level)
    return float(diff), float(lo), float(hi)


def bootstrap_t_from_sums(
    sums: np.ndarray,
    counts: np.ndarray,
    resampling: Resampling = Resampling(),  # noqa: B008
    rng: np.random.Generator | None = None,
):
    """:func:`grouped_bootstrap_t_ci` from per-group sums and counts (..., G), vectorised over the
    leading axes (one generator for all of them: ``rng``, else ``resampling.seed``'s)."""
    sums, counts = np.asarray(sums, float), np.asarray(counts, float)
    mean, var, _ = cluster_moments(sums, counts)
    g = sums.shape[-1]
    if g < 2:
        nan = np.full_like(mean, np.nan)
        return mean, nan, nan
    rng = np.random.default_rng(resampling.seed) if rng is None else rng
    picks = rng.integers(0, g, size=(*sums.shape[:-1], int(resampling.n_boot), g))
    lead = sums[..., None, :]
    s = np.take_along_axis(np.broadcast_to(lead, picks.shape), picks, -1)
    c = np.take_along_axis(np.broadcast_to(counts[..., None, :], picks.shape), picks, -1)
    m_star, v_star, _ = cluster_moments(s, c)
    ok = v_star > 0
    t_star = np.where(ok, (m_star - mean[..., None]) / np.sqrt(np.where(ok, v_star, 1.0)), np.nan)
    alpha = (1 - resampling.level) / 2
    se = np.sqrt(var)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN: every resample degenerate
        q_lo = np.nanquantile(t_star, alpha, axis=-1)
        q_hi = np.nanquantile(t_star, 1 - alpha, axis=-1)
    lo, hi = mean - q_hi * se, mean - q_lo * se
    flat = var == 0  # every group's mean the same: no spread to studentize by
    return mean, np.where(flat, mean, lo), np.where(flat, mean, hi)


def grouped_bootstrap_t_ci(
    values: np.ndarray,
    groups: np.ndarray,
    resampling: Resampling = Resampling(),  # noqa: B008
) -> tuple[float, float, float]:
    """Mean of ``values`` and its studentized (bootstrap-t) interval resampling whole ``groups``:
    each resample's mean minus the sample's, over the resample's own cluster-robust (CR1)
    standard error, gives the t quantiles that scale the sample's standard error. It corrects
    the percentile interval's narrowness and, by the studentizing, much of a skewed per-group
    mean's bias: at 10-21 signs with per-sign differences as skewed as an exponential's the
    percentile interval covers 0.88-0.89, the CR1 t interval 0.91, this one 0.94
    (``tests/evaluation/test_interval_coverage.py``). Resamples whose groups all share one mean
    have no spread and are left out; NaN below 2 groups."""
    if len(values) == 0:
        return float("nan"), float("nan"), float("nan")
    mean, lo, hi = bootstrap_t_from_sums(*group_sums(values, groups), resampling)
    return float(mean), float(lo), float(hi)


# the exact two-sided Wilcoxon signed-rank p cannot fall below 2 / 2**n over n groups (0.125 at 4,
# 0.0625 at 5, 0.031 at 6): below 6 groups no difference can reach p < 0.05
MIN_WILCOXON_GROUPS = 6


def group_wilcoxon_p(diff: np.ndarray, groups: np.ndarray, min_groups: int = 2) -> float:
    """Wilcoxon signed-rank p of the per-group mean differences (groups whose mean is 0 left
    out); NaN with fewer than ``min_groups`` such groups."""
    from scipy import stats

    per_group = pd.Series(np.asarray(diff, float)).groupby(np.asarray(groups)).mean()
    nonzero = per_group[per_group != 0]
    return float(stats.wilcoxon(nonzero).pvalue) if len(nonzero) >= max(2, min_groups) else float("nan")


# Comparisons fixed in advance (issue 31), before any table is looked at: every night input against
# the night frame as it is and against its CLAHE conversion, on the same frames, map and retrieval;
# and every other feature configuration against SIFT on the same input.
PLANNED_REFERENCES = ("night as is", "night → clahe")
FEATURE_REFERENCE = "sift"
COMPARISON_COLUMNS = ["kind", "features", "input", "reference_features", "reference_input"]


def planned_comparisons(
    keys: pd.DataFrame,
    references: tuple[str, ...] | list[str] = PLANNED_REFERENCES,
    feature_reference: str = FEATURE_REFERENCE,
    control_prefix: str = "day",
) -> pd.DataFrame:
    """Every comparison the map-localization table makes, from its key rows ``keys`` (columns
    ``input``, optionally ``features``, and any strata: ``traversal``, ``retrieval``,
    ``protocol``...; duplicates are fine, e.g. a per-frame table). One row per comparison: the
    strata, ``kind`` (``input``: an input against a reference input, same features; ``features``:
    a feature configuration against ``feature_reference``, same input), the compared
    ``features``/``input`` and the ``reference_features``/``reference_input``.

    Inputs whose name starts with ``control_prefix`` (the day control) are compared with nothing;
    a reference is compared with the other references once (CLAHE against the night as is, not
    also the mirror); a reference absent from a stratum gives no comparison there. The list
    depends on the configured inputs, features, traversals and retrievals only, never on results."""
    keys = keys.copy()
    if "features" not in keys:
        keys["features"] = ""
    strata = [c for c in keys.columns if c not in ("input", "features")]
    keys = keys[[*strata, "features", "input"]].drop_duplicates()
    keys = keys[~keys["input"].astype(str).str.startswith(control_prefix)]
    references = list(references)
    rows = []
    for stratum, g in keys.groupby([*strata, "features"], sort=True, dropna=False):
        *values, features = stratum  # a list of keys: always a tuple
        present = set(g["input"])
        for name in sorted(present):
            for ref in references:
                if ref == name or ref not in present:
                    continue
                if name in references and references.index(name) < references.index(ref):
                    continue  # the mirror of a comparison already listed
                rows.append([*values, "input", features, name, features, ref])
    for stratum, g in keys.groupby([*strata, "input"], sort=True, dropna=False):
        *values, name = stratum
        present = set(g["features"])
        if feature_reference not in present:
            continue
        for features in sorted(present - {feature_reference}):
            rows.append([*values, "features", features, name, feature_reference, name])
    out = pd.DataFrame(rows, columns=[*strata, *COMPARISON_COLUMNS])
    return out.sort_values([*strata, "kind", "features", "input", "reference_input"]).reset_index(drop=True)


def comparison_count(planned: pd.DataFrame) -> dict[str, int]:
    """How many comparisons :func:`planned_comparisons` lists (for the README): in all and by kind.
    Each is one interval at the comparison threshold; at a 95 % level each, about 5 % of true
    null differences are expected to come out clear of zero by chance."""
    by_kind = planned["kind"].value_counts()
    return {
        "comparisons": int(len(planned)),
        "input_comparisons": int(by_kind.get("input", 0)),
        "feature_comparisons": int(by_kind.get("features", 0)),
    }
