"""Does the colony learn phototaxis? 10 runs x 30 generations x 2 robots per seed, inproc, 2 jobs.

Prints, per seed, the report's summary (first/last 5 means, paired Wilcoxon over the runs) and
the table of acquired associations next to the paper's table 1; ``--markdown FILE`` writes it.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from pega.analysis.report import summarise
from pega.analysis.rundata import load_run
from pega.analysis.tables import association_counts, markdown
from pega.deploy.launcher import launch
from pega.schemas.config import ColonyConfig


def one_seed(seed: int, runs: int, generations: int, jobs: int) -> str:
    cfg = ColonyConfig().with_run(robots=2, generations=generations, seed=seed, runs=runs, transport="inproc")
    with tempfile.TemporaryDirectory() as d:
        launch(cfg, Path(d), jobs=jobs)
        data = load_run(d)
        s = summarise(data)
        table = markdown(data.task.layout, association_counts(data.task.layout, data.final_best()), "phototaxis")
    p = "-" if s["wilcoxon_p"] is None else f"{s['wilcoxon_p']:.3g}"
    return (f"### seed {seed}\n\nfirst {s['k']} generations {s['first5_mean']:.1f} %, last {s['k']} "
            f"{s['last5_mean']:.1f} % (paired Wilcoxon over {runs} runs, one-sided p = {p}); "
            f"{s['sim_minutes_mean']:.0f} simulated minutes per run\n\n{table}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--generations", type=int, default=30)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--markdown", type=Path)
    args = ap.parse_args()
    parts = [one_seed(int(s), args.runs, args.generations, args.jobs) for s in args.seeds.split(",")]
    print("\n".join(parts))
    if args.markdown:
        args.markdown.write_text("\n".join(parts))


if __name__ == "__main__":
    main()
