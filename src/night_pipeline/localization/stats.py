"""Bootstrap intervals and error summaries."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from night_pipeline.evaluation.statistics import Resampling
from night_pipeline.localization.errors import BENCHMARK_THRESHOLDS, share_within


def bootstrap_interval(
    values: np.ndarray,
    statistic: Callable[[np.ndarray], np.ndarray] = np.median,
    resampling: Resampling = Resampling(1000),  # noqa: B008  (frozen: a shared default is safe)
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic`` (applied along axis 1 of resamples)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return float("nan"), float("nan")
    rng = np.random.default_rng(resampling.seed)
    samples = v[rng.integers(0, len(v), size=(int(resampling.n_boot), len(v)))]
    stats = statistic(samples, axis=1)
    alpha = (1.0 - resampling.level) / 2.0
    lo, hi = np.quantile(stats, [alpha, 1.0 - alpha])
    return float(lo), float(hi)


def summarise_errors(
    t_err: np.ndarray,
    r_err: np.ndarray,
    resampling: Resampling = Resampling(1000),  # noqa: B008  (frozen: a shared default is safe)
    thresholds=BENCHMARK_THRESHOLDS,
) -> dict[str, float]:
    """Median and mean translation (m) and rotation (deg) errors with bootstrap intervals, and the
    share of frames within each benchmark threshold."""
    out: dict[str, float] = {"frames": int(len(t_err))}
    for name, values in (("translation_m", t_err), ("rotation_deg", r_err)):
        for stat, fn in (("median", np.median), ("mean", np.mean)):
            v = np.asarray(values, float)
            out[f"{stat}_{name}"] = float(fn(v)) if len(v) else float("nan")
            lo, hi = bootstrap_interval(v, fn, resampling)
            out[f"{stat}_{name}_lo"], out[f"{stat}_{name}_hi"] = lo, hi
    out.update(share_within(t_err, r_err, thresholds))
    return out
