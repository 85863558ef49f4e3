"""Intervals and tests that respect how the test patches were drawn: a few physical signs,
each seen in several frames. Resampling patches as if independent would make intervals too
narrow, so the bootstrap resamples *signs* (groups) with replacement."""

from __future__ import annotations

from dataclasses import dataclass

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
    """Proposed minus other on the same patches: the mean difference with a grouped bootstrap
    interval, and a Wilcoxon signed-rank test on per-group mean differences (the groups,
    not the patches, are the independent units)."""
    from scipy import stats

    diff = (proposed - other).to_numpy(float)
    mean, lo, hi = grouped_bootstrap_ci(diff, groups.to_numpy(), resampling)
    per_group = pd.Series(diff).groupby(groups.to_numpy()).mean()
    nonzero = per_group[per_group != 0]
    p = float(stats.wilcoxon(nonzero).pvalue) if len(nonzero) >= 2 else float("nan")
    return {
        "mean_difference": mean,
        "ci_low": lo,
        "ci_high": hi,
        "groups": int(len(per_group)),
        "wilcoxon_p": p,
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
