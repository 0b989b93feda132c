"""Does the colony learn phototaxis? 10 runs x 30 generations x 2 robots per seed, inproc, 2 jobs.

Prints, per seed: mean fitness of the first and last 5 generations, a paired Wilcoxon test over
the runs, and the table of acquired input-output associations of the final best strings (like
the paper's table 1). ``--markdown FILE`` also writes it as Markdown.
"""

from __future__ import annotations

import argparse
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np
from scipy.stats import wilcoxon

from deploy.launcher import launch
from pega_core.genome import str_to_bits
from pega_core.tasks import get_task
from services.config import ColonyConfig
from services.records import read_records

PAPER = {"light_front": (19, 1, 1), "light_left": (0, 20, 0), "light_right": (1, 2, 17),
         "light_back": (0, 17, 3)}
LABEL = {"light_front": "Strongest light ahead", "light_left": "Strongest light on left",
         "light_right": "Strongest light on right", "light_back": "Strongest light behind"}


def one_seed(seed: int, runs: int, generations: int, jobs: int) -> tuple[str, dict]:
    cfg = ColonyConfig().with_run(robots=2, generations=generations, seed=seed, runs=runs, transport="inproc")
    with tempfile.TemporaryDirectory() as d:
        summary = launch(cfg, Path(d), jobs=jobs)
        recs = read_records(Path(d) / "generations.jsonl")
    first = [np.mean([r["fitness"] for r in recs if r["run"] == k and r["generation"] < 5]) for k in range(runs)]
    last = [np.mean([r["fitness"] for r in recs if r["run"] == k and r["generation"] >= generations - 5])
            for k in range(runs)]
    p = wilcoxon(last, first, alternative="greater").pvalue if runs >= 5 else float("nan")
    layout = get_task("phototaxis").layout
    table = {f.name: Counter() for f in layout.fields}
    for r in recs:
        if r["generation"] == generations - 1:
            for field, choice in layout.describe(str_to_bits(r["best_bits"])).items():
                table[field][choice] += 1
    sim_min = np.mean([s["t_sim"] for s in summary["runs"]]) / 60
    lines = [f"### seed {seed}", "",
             f"first 5 generations {np.mean(first):.1f} %, last 5 {np.mean(last):.1f} % "
             f"(paired Wilcoxon over {runs} runs, one-sided p = {p:.3g}); "
             f"{sim_min:.0f} simulated minutes per run", "",
             "| sensor input | forward | left | right | paper (F/L/R) |", "|---|---|---|---|---|"]
    for name in ("light_front", "light_left", "light_right", "light_back"):
        c = table[name]
        lines.append(f"| {LABEL[name]} | {c['forward']} | {c['left']} | {c['right']} | "
                     f"{'/'.join(map(str, PAPER[name]))} |")
    return "\n".join(lines) + "\n", {"first5": float(np.mean(first)), "last5": float(np.mean(last)), "p": p}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--generations", type=int, default=30)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--markdown", type=Path)
    args = ap.parse_args()
    parts = []
    for seed in (int(s) for s in args.seeds.split(",")):
        text, _ = one_seed(seed, args.runs, args.generations, args.jobs)
        print(text)
        parts.append(text)
    if args.markdown:
        args.markdown.write_text("\n".join(parts))


if __name__ == "__main__":
    main()
