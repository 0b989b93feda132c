"""Faults: robots that crash and come back from their state file, robots that freeze and thaw."""

from __future__ import annotations

import json
import os
import signal

from services.records import read_records

from services.config import from_dict

from .conftest import StateTap, fast_config, zenoh_colony


def _generations(recs, robot):
    return [r["generation"] for r in recs if r["robot"] == robot]


def test_a_crashed_robot_restarts_from_its_state_file_and_rejoins(tmp_path, reaper):
    # generations long enough (in wall time) that the restarted process is back before the end
    cfg = from_dict({"brain": {"eval_s": 60.0, "seek_s": 20.0}}).with_run(robots=3, generations=5, seed=5,
                                                                          colony="restart")
    with zenoh_colony(cfg, tmp_path, reaper, restart_dead=True) as (colony, tap, start):
        start()
        assert tap.wait_for(lambda r: r["robot"] == 1 and r["generation"] == 1)
        victim = colony.robots[1]
        os.kill(victim.pid, signal.SIGKILL)
        assert colony.wait_run() == 0
        colony.reap()
        assert colony.restarts == 1
    recs = read_records(tmp_path / "runs" / "000" / "generations.jsonl")
    for rid in (0, 1, 2):
        assert _generations(recs, rid) == [0, 1, 2, 3, 4], f"robot {rid}: a generation lost or recorded twice"
    pids = {r["pid"] for r in recs if r["robot"] == 1}
    assert len(pids) == 2, "robot 1's later generations come from the restarted process"
    first_after = min((r for r in recs if r["robot"] == 1 and r["pid"] != recs[0]["pid"]),
                      key=lambda r: r["generation"])
    before = [r for r in recs if r["robot"] == 1 and r["generation"] == first_after["generation"] - 1][0]
    assert first_after["best_fitness"] >= before["best_fitness"], "the best string survived the crash"
    counters = json.loads((tmp_path / "runs" / "000" / "summary.json").read_text())["transport"]
    assert counters["deaths"] == 1 and counters["rejoins"] == 1


def test_a_frozen_robot_is_dropped_and_rejoins_when_it_continues(tmp_path, reaper):
    cfg = fast_config(robots=3, generations=4, seed=6, colony="freeze")
    with zenoh_colony(cfg, tmp_path, reaper) as (colony, tap, start):
        states = StateTap(colony.session, "freeze")
        start()
        assert tap.wait_for(lambda r: r["robot"] == 2 and r["generation"] == 0)
        frozen = colony.robots[2]
        os.kill(frozen.pid, signal.SIGSTOP)
        try:
            assert states.wait_for(lambda s: 2 in s["dead"]), "the world never noticed the frozen robot"
            tick_dead = states.last["tick"]
            assert states.wait_for(lambda s: s["tick"] > tick_dead + 50), "the others stopped with it"
        finally:
            os.kill(frozen.pid, signal.SIGCONT)
        assert states.wait_for(lambda s: 2 not in s["dead"]), "the thawed robot never rejoined"
        assert colony.wait_run() == 0
    recs = read_records(tmp_path / "runs" / "000" / "generations.jsonl")
    for rid in (0, 1, 2):
        gens = _generations(recs, rid)
        assert gens == sorted(set(gens)) and gens == list(range(len(gens))), f"robot {rid}: {gens}"
    assert _generations(recs, 0) == [0, 1, 2, 3]
    counters = json.loads((tmp_path / "runs" / "000" / "summary.json").read_text())["transport"]
    assert counters["deaths"] >= 1 and counters["rejoins"] >= 1
