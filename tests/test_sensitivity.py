"""`python -m pega.analysis.sensitivity`: which verdicts of a baseline change with one value."""

from __future__ import annotations

import json
import subprocess
import sys

from pega.analysis import sensitivity


def _ablation(path, cells):
    path.mkdir(parents=True)
    rows = [{"experiment": e, "cell": c, "wilcoxon_p": p, "reeval_p": r} for c, exps in cells.items()
            for e, (p, r) in exps.items()]
    (path / "ablation.json").write_text(json.dumps({"cells": rows}))


def test_changes_count_only_measured_verdicts_that_cross_alpha():
    base = {"a": {"p": 0.01, "reeval_p": 0.2}, "b": {"p": 0.3, "reeval_p": 0.04}}
    cell = {"a": {"p": 0.06, "reeval_p": 0.01}, "b": {"p": 0.04, "reeval_p": None}}
    assert sensitivity.changes(base, cell) == ["a no longer rises", "a beats random", "b rises"]
    assert sensitivity.changes(base, base) == []
    assert sensitivity.changes(base, {"a": {"p": 0.049, "reeval_p": 0.5}}) == []  # same side of 0.05


def test_the_command_prints_one_row_per_cell_against_a_control_cell(tmp_path):
    _ablation(tmp_path / "control", {"x=1": {"a": (0.01, 0.2), "b": (0.3, 0.04)}})
    _ablation(tmp_path / "sens", {"x=0.5": {"a": (0.2, 0.01)}, "x=2": {"a": (0.01, 0.2), "b": (0.02, 0.5)}})
    res = subprocess.run([sys.executable, "-m", "pega.analysis.sensitivity", "--baseline", tmp_path / "control",
                          tmp_path / "sens"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    rows = {line.split("|")[1].strip(): line for line in res.stdout.splitlines() if line.startswith("| x=")}
    assert "not run" in rows["x=0.5"] and rows["x=0.5"].endswith("| 0 of 1 | 1 of 1 | 2 |")
    assert rows["x=2"].endswith("| 2 of 2 | 0 of 2 | 2 |") and "**0.02** / 0.5" in rows["x=2"]
    assert "- x=2: b rises, b no longer beats random" in res.stdout
    bad = subprocess.run([sys.executable, "-m", "pega.analysis.sensitivity", "--baseline", tmp_path / "sens",
                          tmp_path / "control"], capture_output=True, text=True)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "one cell" in bad.stderr
