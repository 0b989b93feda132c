"""study/cells.py: many cells' runs on one shared pool give the records of one launch per cell."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from pega.study.cells import Cell, pooled, run_cells
from pega.deploy.launcher import launch
from pega.schemas.config import from_dict

from .conftest import records

FAST = {"brain": {"eval_s": 4.0, "seek_s": 6.0}}


def _cells(root, resume=True):
    a = from_dict(FAST).with_run(task="phototaxis", robots=2, runs=3, generations=2, seed=3, transport="inproc")
    b = from_dict(FAST).with_run(task="avoidance", robots=1, runs=2, generations=2, seed=4, transport="inproc")
    return [Cell("a", a, root / "a", resume), Cell("b", b, root / "b", resume)]


def _records(cell) -> list[dict]:
    return records(cell.out / "generations.jsonl")  # pid aside: a worker's pid is not a record's content


def test_pooled_cells_equal_one_launch_per_cell_and_report_in_order(tmp_path):
    alone = _cells(tmp_path / "alone")
    for c in alone:
        launch(c.cfg, c.out, jobs=1)
    shared = _cells(tmp_path / "shared")
    assert pooled(shared, 2) and not pooled(shared, 1)
    seen, runs = [], []
    run_cells(shared, 2, on_done=lambda c, s, wall: seen.append((c.label, len(s["runs"]), wall >= 0)),
              on_run=lambda: runs.append(1))
    assert seen == [("a", 3, True), ("b", 2, True)], "each cell announced once, in order, with every run"
    assert len(runs) == 5
    for x, y in zip(alone, shared):
        assert _records(x) == _records(y) and _records(x), f"cell {x.label}: the pool changed the records"
        assert [r["run"] for r in json.loads((y.out / "summary.json").read_text())["runs"]] == list(range(x.cfg.run.runs))


def test_an_interrupted_pool_keeps_finished_runs_and_a_resume_does_only_the_rest(tmp_path):
    cells = _cells(tmp_path)
    count = []

    def stop_after_two():
        count.append(1)
        if len(count) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_cells(cells, 2, on_run=stop_after_two)
    kept = {c.label: len(json.loads((c.out / "summary.json").read_text())["runs"]) for c in cells}
    assert sum(kept.values()) >= 2, f"finished runs were not merged into their cells' summaries: {kept}"
    stamps = {p: p.stat().st_mtime_ns for c in cells for p in (c.out / "runs").glob("*/summary.json")}
    redone = []
    run_cells(cells, 2, on_run=lambda: redone.append(1))
    assert len(redone) == 5 - len(stamps), "a finished run was run again"
    assert all(p.stat().st_mtime_ns == t for p, t in stamps.items())
    fresh = _cells(tmp_path / "fresh")
    run_cells(fresh, 2)
    assert [_records(c) for c in cells] == [_records(c) for c in fresh], "interrupt + resume != one go"


def test_a_cell_that_cannot_resume_stops_everything_before_any_run(tmp_path):
    from pega.schemas.config import ConfigError

    cells = _cells(tmp_path)
    other = cells[1].cfg.with_run(seed=99)
    launch(other, cells[1].out, jobs=1)  # the second directory holds runs of another configuration
    with pytest.raises(ConfigError, match="another configuration"):
        run_cells(cells, 2)
    assert not (cells[0].out / "runs").exists(), "the first cell ran before the second was checked"


def test_the_pools_fork_server_never_loads_zenoh():
    """Pool workers are forked from a server that imported POOL_PRELOAD (deploy.processes): a
    process with Zenoh's threads must never be forked, so those modules must not load it."""
    code = ("import sys; from pega.deploy.processes import POOL_PRELOAD\n"
            "for m in POOL_PRELOAD: __import__(m)\n"
            "print(sorted(k for k in ('zenoh', 'numba') if k in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]", "the pool's fork server would load " + out.stdout
