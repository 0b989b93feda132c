"""Summary statistics of a set of runs: first/last-5 means and a paired Wilcoxon test."""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import wilcoxon


K = 5


def first_last(fitness: np.ndarray, k: int = K) -> tuple[np.ndarray, np.ndarray]:
    """Per run, the mean fitness of the first k and of the last k generations (k shrinks to
    half the generations for short runs)."""
    k = max(1, min(k, fitness.shape[1] // 2 or 1))
    return np.nanmean(fitness[:, :k], axis=1), np.nanmean(fitness[:, -k:], axis=1)


def paired_wilcoxon(last: np.ndarray, first: np.ndarray) -> float:
    """One-sided p that last > first (NaN when there are too few runs or no differences)."""
    diffs = np.asarray(last) - np.asarray(first)
    diffs = diffs[~np.isnan(diffs)]
    if len(diffs) < 2 or np.allclose(diffs, 0):
        return math.nan
    return float(wilcoxon(diffs, alternative="greater").pvalue)
