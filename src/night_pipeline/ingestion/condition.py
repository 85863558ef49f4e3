"""Day or night from luminance, for traversals whose condition is not given."""

from __future__ import annotations

import numpy as np


def classify_condition(mean_luminances, threshold: float) -> tuple[str, float]:
    """``('night' | 'day', median)``: night when the median frame luminance (0..1) is below
    ``threshold``. The median keeps a few bright frames (a tunnel exit, a lit shop) from
    deciding for the whole traversal."""
    values = np.asarray(list(mean_luminances), dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        raise ValueError("no decodable frame to classify the traversal's condition from")
    median = float(np.median(values))
    return ("night" if median < float(threshold) else "day"), median
