"""Summary statistics of a set of runs: first/last-5 means, a paired Wilcoxon test, mean ± CI."""

from __future__ import annotations

import math

import numpy as np


K = 5


def effective_k(generations: int, k: int = K) -> int:
    """The k first_last uses: ``k``, shrunk to half the generations for short runs (at least 1)."""
    return max(1, min(k, generations // 2 or 1))


#: The level below which a p-value counts as a verdict (rises, beats random) in every table.
ALPHA = 0.05


def significant(p) -> bool:
    """p was measured (not None) and is below ALPHA."""
    return p is not None and p < ALPHA


def bold_p(p) -> str:
    """A p-value for a markdown table: two significant digits, bold below ALPHA, "-" if unmeasured."""
    return "-" if p is None else (f"**{p:.2g}**" if p < ALPHA else f"{p:.2g}")


def first_last(fitness: np.ndarray, k: int = K) -> tuple[np.ndarray, np.ndarray]:
    """Per run, the mean fitness of the first k and of the last k generations (k shrinks to
    half the generations for short runs)."""
    k = effective_k(fitness.shape[1], k)
    return np.nanmean(fitness[:, :k], axis=1), np.nanmean(fitness[:, -k:], axis=1)


def binom_at_least(k: int, n: int, p: float) -> float:
    """P(X >= k) for X ~ Binomial(n, p), summed term by term in logs (math.lgamma; relative error
    ~1e-12): scipy.stats.binom.sf(k - 1, n, p) without scipy.stats' ~1.5 s import, which a
    single run's report would otherwise pay for this one number."""
    if k <= 0:
        return 1.0
    if k > n or p <= 0.0:
        return 0.0
    if p >= 1.0:
        return 1.0
    lp, lq, ln = math.log(p), math.log1p(-p), math.lgamma(n + 1)
    total = math.fsum(math.exp(ln - math.lgamma(j + 1) - math.lgamma(n - j + 1) + j * lp + (n - j) * lq)
                      for j in range(k, n + 1))
    return min(total, 1.0)


def paired_wilcoxon(last: np.ndarray, first: np.ndarray) -> float:
    """One-sided p that last > first (NaN when there are too few runs or no differences).
    scipy's method "auto": for up to 50 pairs an exact p (zero differences dropped; with tied
    differences scipy 1.17 enumerates the sign flips, tests/test_reports.py checks it), the normal
    approximation above that."""
    diffs = np.asarray(last) - np.asarray(first)
    diffs = diffs[~np.isnan(diffs)]
    if len(diffs) < 2 or np.allclose(diffs, 0):
        return math.nan
    from scipy.stats import wilcoxon  # here: importing scipy.stats costs a CLI ~1.6 s

    return float(wilcoxon(diffs, alternative="greater").pvalue)


def curve_measures(fitness: np.ndarray, k: int = K) -> dict:
    """The paper's measures of one curve (runs x generations): mean of the first and last k
    generations over the runs, the one-sided paired Wilcoxon p of last > first (None when
    undefined), and how many runs ended higher than they began."""
    first, last = first_last(fitness, k)
    p = paired_wilcoxon(last, first)
    return {"first5_mean": float(np.nanmean(first)), "last5_mean": float(np.nanmean(last)),
            "k": effective_k(fitness.shape[1], k), "wilcoxon_p": None if math.isnan(p) else p,
            "improved_runs": int(np.sum(last > first))}


def mean_ci(x, level: float = 0.95) -> tuple[float, float]:
    """Mean of ``x`` (NaNs dropped) and the half-width of its Student-t confidence interval
    (NaN half-width for fewer than 2 values; NaN mean for none)."""
    x = np.asarray(x, dtype=float)
    x = x[~np.isnan(x)]
    if len(x) == 0:
        return math.nan, math.nan
    if len(x) < 2:
        return float(x[0]), math.nan
    from scipy.stats import t as student_t

    half = student_t.ppf(0.5 + level / 2, len(x) - 1) * np.std(x, ddof=1) / math.sqrt(len(x))
    return float(np.mean(x)), float(half)


def curve_ci(fitness: np.ndarray, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Per generation (column), the mean over runs and the half-width of its t interval."""
    pairs = [mean_ci(col, level) for col in np.asarray(fitness, dtype=float).T]
    return np.array([m for m, _ in pairs]), np.array([h for _, h in pairs])
