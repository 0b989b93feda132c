"""Sensitivity tables: which verdicts of a baseline change when one value is changed.

A verdict is an experiment's "rises" (current string, first 5 -> last 5, one-sided Wilcoxon
p < 0.05) or "beats random" (re-evaluated best strings against random strings, `pega reeval`,
p < 0.05). The baseline is either an ablation directory (its cells by experiment: a control cell,
the default value on the same seeds) or a reproduce / experiment directory read over its first K
runs (`pega report DIR --first-runs K`); every other argument is an ablation directory whose cells
are compared with it, one row per cell. A verdict whose p was not measured changes nothing.

    python -m pega.analysis.sensitivity --baseline runs/p19-confirm --first-runs 10 runs/p19-sens/eval_s ...
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .stats import bold_p, significant

def ablation_rows(path: Path) -> dict[str, dict[str, dict]]:
    """cell -> experiment -> {"p", "reeval_p"} of an ablation directory's ablation.json."""
    out: dict[str, dict[str, dict]] = {}
    for c in json.loads((Path(path) / "ablation.json").read_text())["cells"]:
        out.setdefault(c["cell"], {})[c["experiment"]] = {"p": c["wilcoxon_p"], "reeval_p": c["reeval_p"]}
    return out


def baseline_rows(path: Path, first_runs: int | None) -> dict[str, dict]:
    """experiment -> {"p", "reeval_p"} of the baseline (see the module's docstring)."""
    path = Path(path)
    if (path / "ablation.json").exists():
        cells = ablation_rows(path)
        if len(cells) != 1:
            raise ValueError(f"{path}: a baseline ablation has one cell, not {len(cells)}")
        return next(iter(cells.values()))
    from .headline import headline

    return {r["experiment"]: {"p": r["p"], "reeval_p": r["reeval_p"]} for r in headline(path, first_runs)}


def changes(base: dict[str, dict], cell: dict[str, dict]) -> list[str]:
    """The verdicts of ``cell`` that differ from ``base``'s, in words, experiment by experiment."""
    out = []
    for exp, row in cell.items():
        b = base.get(exp)
        if b is None:
            continue
        for key, yes, no in (("p", "rises", "no longer rises"), ("reeval_p", "beats random", "no longer beats random")):
            if row[key] is not None and b[key] is not None and significant(row[key]) != significant(b[key]):
                out.append(f"{exp} {yes if significant(row[key]) else no}")
    return out


def table(base: dict[str, dict], cells: dict[str, dict[str, dict]], base_label: str = "baseline") -> str:
    """Markdown: one row per cell (the baseline first), one column per experiment of the baseline
    ("current p / re-evaluated p", bold below ALPHA; "not run" where a cell lacks it), then the
    counts of rising and random-beating experiments and of changed verdicts; then each cell's
    changed verdicts in words."""
    exps = list(base)
    head = "| cell | " + " | ".join(exps) + " | rises | beats random | verdicts changed |"
    lines = [head, "|---|" + "---|" * (len(exps) + 3)]
    for label, row in [(base_label, base), *cells.items()]:
        ran = [e for e in exps if e in row]
        rises = sum(significant(row[e]["p"]) for e in ran)
        beats = sum(significant(row[e]["reeval_p"]) for e in ran)
        changed = "–" if row is base else str(len(changes(base, row)))
        vals = [f"{bold_p(row[e]['p'])} / {bold_p(row[e]['reeval_p'])}" if e in row else "not run" for e in exps]
        lines.append(f"| {label} | " + " | ".join(vals) + f" | {rises} of {len(ran)} | {beats} of {len(ran)} | {changed} |")
    lines.append("")
    lines += [f"- {label}: {', '.join(changes(base, row)) or 'none'}" for label, row in cells.items()]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Print the table of every cell of the ablation directories against the baseline."""
    ap = argparse.ArgumentParser(prog="python -m pega.analysis.sensitivity", description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", type=Path, required=True, help="an ablation directory of one cell, or a "
                    "reproduce / experiment directory")
    ap.add_argument("--first-runs", type=int, default=None, metavar="K", help="the baseline's first K runs")
    ap.add_argument("ablations", type=Path, nargs="+", help="ablation directories (pega ablate --out)")
    args = ap.parse_args(argv)
    if args.first_runs is not None and args.first_runs < 1:
        ap.error(f"--first-runs: {args.first_runs} is not a positive number of runs")
    try:
        base = baseline_rows(args.baseline, args.first_runs)
        cells = {cell: row for d in args.ablations for cell, row in ablation_rows(d).items()}
    except (OSError, ValueError, KeyError) as exc:
        print(f"sensitivity: {exc}", file=sys.stderr)
        return 2
    print(table(base, cells, f"{args.baseline}" + (f", first {args.first_runs} runs" if args.first_runs else "")), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
