"""The sweep's headline across methods: every cell's final best strings re-evaluated in fresh
episodes (`pega reeval SWEEPDIR`), the run as the unit.

The robots of one run are not independent samples (PEGA's exchange copies strings between them,
and they share one arena), so a cell's figure is the mean over its runs of each run's mean
re-evaluated string, with a Student-t 95 % interval over the runs. Each method is compared with
the reference method (``pega``) at the same colony size by a two-sided Mann–Whitney U test over
runs (10 against 10 in the documented sweep), and the whole family of those comparisons is
Holm-corrected: a method "beats" the reference where it is higher and its Holm-adjusted p is
below 0.05. Random strings' level in the same cell's world is given beside each cell.
Pure analysis: fitness samples in, numbers and lines out.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from .stats import mean_ci

ALPHA = 0.05
REFERENCE = "pega"


@dataclass(frozen=True, slots=True)
class Cell:
    """One (method, size) cell's re-evaluation over runs: ``runs`` per-run means, their mean and
    95 % half-width, and the mean of the random strings' per-string means."""

    method: str
    size: int
    run_means: tuple[float, ...]
    mean: float
    ci_half: float
    random_mean: float


def run_means(best: Sequence[Sequence[float]], run_of: Sequence[int]) -> np.ndarray:
    """Per run (in run order), the mean over its robots of each robot's mean re-evaluated fitness;
    ``run_of[i]`` is the run of best string i. Strings without a finite sample are left out."""
    if len(best) != len(run_of):
        raise ValueError(f"{len(best)} best strings for {len(run_of)} run labels")
    per: dict[int, list[float]] = {}
    for samples, run in zip(best, run_of):
        x = np.atleast_1d(np.asarray(samples, dtype=float))
        x = x[np.isfinite(x)]
        if len(x):
            per.setdefault(int(run), []).append(float(np.mean(x)))
    return np.array([np.mean(per[r]) for r in sorted(per)])


def cell(method: str, size: int, best: Sequence[Sequence[float]], run_of: Sequence[int],
         random: Sequence[Sequence[float]]) -> Cell:
    """The cell's figures from its reeval.json samples (``run_of``: each best string's run)."""
    means = run_means(best, run_of)
    mean, half = mean_ci(means)
    rnd = [float(np.mean(np.asarray(s, dtype=float)[np.isfinite(s)])) for s in random
           if np.isfinite(np.asarray(s, dtype=float)).any()]
    return Cell(method, size, tuple(float(x) for x in means), mean, half,
                float(np.mean(rnd)) if rnd else math.nan)


def holm(ps: Sequence[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values (NaN stays NaN and does not count in the family)."""
    idx = [i for i, p in enumerate(ps) if not math.isnan(p)]
    order = sorted(idx, key=lambda i: ps[i])
    m, out, running = len(idx), [math.nan] * len(ps), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * ps[i]))
        out[i] = running
    return out


def compare(cells: Mapping[tuple[str, int], Cell], reference: str = REFERENCE) -> list[dict]:
    """One row per cell: its figures, its difference from the reference method at the same size,
    the two-sided Mann–Whitney p over runs, the Holm-adjusted p over every such comparison, and
    ``verdict``: "above", "below" or "no difference" (Holm p >= ALPHA); the reference's own rows
    have no test."""
    rows, ps = [], []
    for (m, n), c in sorted(cells.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        ref = cells.get((reference, n))
        p = math.nan
        if ref is not None and m != reference and len(c.run_means) > 1 and len(ref.run_means) > 1:
            from scipy.stats import mannwhitneyu  # here: scipy.stats costs a CLI ~1.5 s to import

            p = float(mannwhitneyu(c.run_means, ref.run_means, alternative="two-sided").pvalue)
        rows.append(asdict(c) | {"diff": (c.mean - ref.mean) if ref is not None else math.nan, "p": p})
        ps.append(p)
    for row, adj in zip(rows, holm(ps)):
        row["p_holm"] = adj
        if math.isnan(adj):
            row["verdict"] = None
        else:
            row["verdict"] = "no difference" if adj >= ALPHA else ("above" if row["diff"] > 0 else "below")
    return rows


def _pm(mean: float, half: float) -> str:
    return f"{mean:.1f}" + ("" if math.isnan(half) else f" ± {half:.1f}")


def answers(rows: Sequence[dict], reference: str = REFERENCE) -> list[str]:
    """The three questions answered in Markdown bullets: the best method at each size (and whether
    its interval separates from the runner-up's), where any method beats the reference, and each
    method's best colony size."""
    sizes = sorted({r["size"] for r in rows})
    out = []
    for n in sizes:
        at = sorted((r for r in rows if r["size"] == n and not math.isnan(r["mean"])), key=lambda r: -r["mean"])
        if not at:
            continue
        top = at[0]
        sep = ""
        if len(at) > 1:
            second = at[1]
            apart = top["mean"] - top["ci_half"] > second["mean"] + second["ci_half"]
            sep = (f"; its interval is {'clear of' if apart else 'overlapping'} that of {second['method']} "
                   f"({_pm(second['mean'], second['ci_half'])})")
        out.append(f"- N = {n}: best re-evaluated strings from **{top['method']}** "
                   f"({_pm(top['mean'], top['ci_half'])} %){sep}.")
    beats = [r for r in rows if r["verdict"] == "above"]
    below = [r for r in rows if r["verdict"] == "below"]
    if beats:
        out.append("- Above " + reference + " (Holm-adjusted p < 0.05): " + ", ".join(
            f"{r['method']} at N = {r['size']} ({r['diff']:+.1f}, p = {r['p_holm']:.3g})" for r in beats) + ".")
    else:
        out.append(f"- No method is above {reference} at any size once the {sum(r['verdict'] is not None for r in rows)} "
                   "comparisons are Holm-corrected.")
    if below:
        out.append(f"- Below {reference} (Holm-adjusted p < 0.05): " + ", ".join(
            f"{r['method']} at N = {r['size']} ({r['diff']:+.1f}, p = {r['p_holm']:.3g})" for r in below) + ".")
    best_size = {}
    for m in sorted({r["method"] for r in rows}, key=lambda m: (m != reference, m)):
        mine = [r for r in rows if r["method"] == m and not math.isnan(r["mean"])]
        if mine:
            best_size[m] = max(mine, key=lambda r: r["mean"])["size"]
    if best_size:
        ref_n = best_size.get(reference)
        same = [m for m, n in best_size.items() if m != reference and n == ref_n]
        out.append(f"- Best colony size (highest mean re-evaluated run): " + ", ".join(
            f"{m} N = {n}" for m, n in best_size.items())
            + (f"; the same as {reference}'s for {', '.join(same)}" if same and ref_n is not None else "")
            + " (the intervals of neighbouring sizes overlap unless the table says otherwise).")
    return out


def markdown(rows: Sequence[dict], reference: str = REFERENCE) -> list[str]:
    """The Markdown table: per size and method, re-evaluated runs (mean ± 95 % CI), random strings,
    the difference from the reference, Mann–Whitney p and Holm p, the verdict."""
    lines = [f"| N | method | re-evaluated best, runs (mean ± 95% CI) | random strings | vs {reference} | p | "
             "Holm p | verdict |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        def f(x, spec):
            return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)
        lines.append(f"| {r['size']} | {r['method']} | {_pm(r['mean'], r['ci_half'])} ({len(r['run_means'])} runs) | "
                     f"{f(r['random_mean'], '.1f')} | {f(r['diff'], '+.1f') if r['method'] != reference else '-'} | "
                     f"{f(r['p'], '.3g')} | {f(r['p_holm'], '.3g')} | {r['verdict'] or '-'} |")
    return lines


def plot(rows: Sequence[dict], methods: Sequence[str], path) -> None:
    """Re-evaluated best (mean ± 95 % CI over runs) against colony size, one line per method;
    each cell's random strings dotted."""
    import matplotlib.pyplot as plt

    sizes = sorted({r["size"] for r in rows})
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for i, m in enumerate(methods):
        mine = sorted((r for r in rows if r["method"] == m), key=lambda r: r["size"])
        if not mine:
            continue
        xs = np.array([r["size"] for r in mine], dtype=float) * (1 + 0.03 * (i - len(methods) / 2))
        ax.errorbar(xs, [r["mean"] for r in mine], yerr=[0 if math.isnan(r["ci_half"]) else r["ci_half"] for r in mine],
                    marker="o", capsize=3, color=f"C{i}", label=m)
    rnd = {n: np.nanmean([r["random_mean"] for r in rows if r["size"] == n]) for n in sizes}
    ax.plot(sizes, [rnd[n] for n in sizes], color="grey", ls=":", label="random strings")
    ax.set(xscale="log", xlabel="colony size N", ylabel="final best strings re-evaluated (%)",
           title="re-evaluated in fresh episodes: mean ± 95% CI over runs")
    ax.set_xticks(sizes, [str(n) for n in sizes])
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
