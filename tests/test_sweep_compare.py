"""The sweep's headline across methods (analysis/sweep_compare.py): the run is the unit, each
method against pega at the same size, Holm-corrected."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pega.analysis import sweep_compare as sc


def test_run_means_average_robots_within_each_run_first():
    best = [[10, 20], [30], [50, 50], [float("nan")]]  # run 0: robots 15 and 30; run 1: 50 (and a NaN robot)
    assert sc.run_means(best, [0, 0, 1, 1]).tolist() == [22.5, 50.0]
    with pytest.raises(ValueError):
        sc.run_means(best, [0, 1])


def test_holm_adjusts_in_order_and_keeps_nan_out_of_the_family():
    adj = sc.holm([0.01, 0.04, math.nan, 0.03])
    assert adj[0] == pytest.approx(0.03) and adj[3] == pytest.approx(0.06) and adj[1] == pytest.approx(0.06)
    assert math.isnan(adj[2])


def _cells(rng) -> dict:
    def make(method, size, mean):
        best = [[x] for x in rng.normal(mean, 3, size * 10)]
        runs = [k // size for k in range(size * 10)]
        return sc.cell(method, size, best, runs, [[20.0], [22.0]])
    return {("pega", 2): make("pega", 2, 40), ("fast", 2): make("fast", 2, 70),
            ("same", 2): make("same", 2, 40), ("pega", 8): make("pega", 8, 50),
            ("fast", 8): make("fast", 8, 30)}


def test_a_clearly_better_method_is_above_an_equal_one_is_not_and_pega_has_no_test():
    rows = sc.compare(_cells(np.random.default_rng(3)))
    by = {(r["method"], r["size"]): r for r in rows}
    assert by[("fast", 2)]["verdict"] == "above" and by[("fast", 8)]["verdict"] == "below"
    assert by[("same", 2)]["verdict"] == "no difference"
    assert by[("pega", 2)]["verdict"] is None and math.isnan(by[("pega", 2)]["p"])
    assert len(by[("fast", 2)]["run_means"]) == 10  # runs, not 20 robots' strings
    assert by[("fast", 2)]["p_holm"] >= by[("fast", 2)]["p"]
    text = "\n".join(sc.answers(rows))
    assert "N = 2: best re-evaluated strings from **fast**" in text
    assert "fast at N = 2" in text.split("Below")[0] and "fast at N = 8" in text.split("Below")[1]
    assert "fast N = 2" in text and "pega N = 8" in text  # each method's best size
    table = sc.markdown(rows)
    assert len(table) == 2 + len(rows) and "| 2 | fast |" in "\n".join(table)
