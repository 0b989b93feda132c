"""Colony-size sweeps: the baselines, arena scaling, resuming, and the sweep report."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from pega.deploy.launcher import launch
from pega.core.baselines import pgta_accept_probability, pgta_send_probability, pgta_step
from pega.schemas.config import from_dict
from pega.schemas.rundir import read_records


def pega(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "pega.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_baselines_behave_as_documented(tmp_path):
    fast = {"brain": {"eval_s": 5.0, "seek_s": 10.0}}
    for method in ("single", "random", "pgta"):
        cfg = from_dict({**fast, "brain": {**fast["brain"], "method": method}}).with_run(
            robots=4, generations=6, seed=2, transport="inproc")
        launch(cfg, tmp_path / method)
        recs = read_records(tmp_path / method / "generations.jsonl")
        assert all(r["partner"] is None for r in recs), "baselines never exchange strings"
        assert all(r["t_sim"] % 5.0 < 0.11 for r in recs), "no seek phase: a generation is one evaluation"
        events = {r["event"] for r in recs}
        if method == "random":
            assert events == {"random"}
        else:
            assert "crossover" not in events
    assert pgta_send_probability(100, 0.5, 0.1) == 0.05 and pgta_send_probability(0, 0.5, 0.1) == 0
    assert pgta_accept_probability(100) == 0 and pgta_accept_probability(25) == 0.75
    new, event = pgta_step(np.zeros(8, np.uint8), 100.0, [(3, 1), (5, 1)], np.random.default_rng(0), 0.3)
    assert new.tolist() == [0, 0, 0, 1, 0, 1, 0, 0] and event == "transfer"


def test_density_grows_the_arena_and_its_obstacles():
    small = from_dict({}).with_run(robots=2, density=2 / 9)
    big = from_dict({}).with_run(robots=32, density=2 / 9)
    assert abs(small.world.arena_w - 3.0) < 1e-9 and small.world.obstacles == 3
    assert abs(big.world.arena_w * big.world.arena_h - 144.0) < 1e-6 and big.world.obstacles == 48
    assert big.resolved() == big, "resolving again does not grow it again"


def test_sweep_runs_every_cell_resumes_and_reports(tmp_path):
    fast = tmp_path.parent / f"{tmp_path.name}-fast.toml"  # a short evaluation and seek, outside the sweep
    fast.write_text("[brain]\neval_s = 5.0\nseek_s = 10.0\n")
    args = ["sweep", "--config", str(fast), "--sizes", "1,2", "--method", "pega,random", "--runs", "2",
            "--generations", "2", "--out", str(tmp_path), "--quiet", "--jobs", "2"]
    res = pega(*args)
    assert res.returncode == 0, res.stderr
    cells = [tmp_path / m / f"n{n}" for m in ("pega", "random") for n in (1, 2)]
    stamps = {c: (c / "runs" / "001" / "summary.json").stat().st_mtime_ns for c in cells}
    again = pega(*args)
    assert again.returncode == 0
    assert {c: (c / "runs" / "001" / "summary.json").stat().st_mtime_ns for c in cells} == stamps, \
        "finished runs were redone"
    other = pega("sweep", "--config", str(fast), "--sizes", "1,2", "--method", "pega,random", "--runs", "3",
                 "--generations", "2", "--out", str(tmp_path), "--quiet")
    assert other.returncode == 2 and "another configuration (runs: 2 -> 3)" in other.stderr
    rep = pega("report", str(tmp_path))
    assert rep.returncode == 0, rep.stderr
    for png in ("learning.png", "time_to_threshold.png", "speedup.png", "interference.png"):
        assert (tmp_path / "report" / png).read_bytes()[:4] == b"\x89PNG"
    summary = json.loads((tmp_path / "report" / "summary.json").read_text())
    assert {(c["method"], c["size"]) for c in summary["cells"]} == {(m, n) for m in ("pega", "random")
                                                                  for n in (1, 2)}
    budget = summary["budget_min"]
    assert abs(budget - 2 * (5 + 10) / 60) < 1e-6  # generations x (eval_s + seek_s), in minutes
    for c in cells:
        s = json.loads((c / "summary.json").read_text())
        assert all(r["end"] == "budget" for r in s["runs"])
    assert all(c["reeval"] is None for c in summary["cells"])
    # the headline: every cell's final best strings re-evaluated against random strings
    again = pega("reeval", str(tmp_path), "--episodes", "1", "--random", "2", "--jobs", "1", "--quiet")
    assert again.returncode == 0, again.stderr
    assert all((c / "reeval.json").exists() for c in cells)
    summary = json.loads((tmp_path / "report" / "summary.json").read_text())
    assert all(c["reeval"]["best"]["strings"] == 2 * c["size"] and c["reeval"]["random"]["strings"] == 2
               for c in summary["cells"])  # 2 runs x N robots final best strings, 2 random strings
    assert "re-evaluated best / random" in (tmp_path / "report" / "summary.md").read_text()


def test_sweep_bad_arguments_exit_2(tmp_path):
    for bad in (["--sizes", "0,2"], ["--method", "pega,magic"], ["--arena", "big"],
                ["--density", "-1"], ["--density", "1", "--arena", "3x3"]):
        res = pega("sweep", "--out", str(tmp_path / "x"), *bad)
        assert res.returncode == 2, (bad, res.stderr)
        assert len(res.stderr.strip().splitlines()) == 1
