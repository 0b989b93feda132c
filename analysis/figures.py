"""The paper's figure pairs: each run's fitness against generation, and mean ± sd over runs."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def individual_runs(fitness: np.ndarray, title: str, path: Path) -> Path:
    """One line per run (mean over its robots) against generation."""
    fig, ax = plt.subplots(figsize=(6, 4))
    gens = np.arange(1, fitness.shape[1] + 1)
    for k, row in enumerate(fitness):
        ax.plot(gens, row, lw=1, alpha=0.8, label=f"run {k}")
    ax.set(xlabel="generation", ylabel="fitness (%)", ylim=(0, 100), title=title)
    if len(fitness) <= 10:
        ax.legend(fontsize=6, ncol=2, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def mean_sd(fitness: np.ndarray, title: str, path: Path) -> Path:
    """Mean over runs with a ± one standard deviation band, against generation."""
    fig, ax = plt.subplots(figsize=(6, 4))
    gens = np.arange(1, fitness.shape[1] + 1)
    mean, sd = np.nanmean(fitness, axis=0), np.nanstd(fitness, axis=0)
    ax.plot(gens, mean, color="C0", lw=2, label=f"mean of {len(fitness)} runs")
    ax.fill_between(gens, mean - sd, mean + sd, color="C0", alpha=0.25, label="± 1 sd")
    ax.errorbar(gens, mean, yerr=sd, fmt="none", ecolor="C0", alpha=0.5, capsize=2)
    ax.set(xlabel="generation", ylabel="fitness (%)", ylim=(0, 100), title=title)
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
