"""The colony over Zenoh: one process per robot, identical records to inproc, deaths, bad input."""

from __future__ import annotations

import json
import math
import os
import signal

import msgpack

from pega.deploy.launcher import launch
from pega.services import keys
from pega.schemas.rundir import read_records

from .conftest import fast_config, records, zenoh_colony


def test_zenoh_records_equal_inproc_records_with_three_robots(tmp_path):
    cfg = fast_config(robots=3, generations=3, seed=7, colony="repro")
    launch(cfg.with_run(transport="inproc"), tmp_path / "inproc")
    summary = launch(cfg.with_run(transport="zenoh"), tmp_path / "zenoh")
    a = records(tmp_path / "inproc" / "generations.jsonl")
    b = records(tmp_path / "zenoh" / "generations.jsonl")
    assert len(a) == 9
    assert a == b
    pids = {r["pid"] for r in read_records(tmp_path / "zenoh" / "generations.jsonl")}
    assert len(pids) == 3 and os.getpid() not in pids, "each robot must be its own process"
    assert summary["runs"][0]["transport"]["dropped"] == {}


def test_a_colony_past_one_sense_batch_gives_the_inproc_records(tmp_path):
    """Above keys.SENSE_BATCH robots every robot has its own senses key: still the same records."""
    n = keys.SENSE_BATCH + 1
    cfg = fast_config(robots=n, generations=1, seed=4, colony="perrobot")
    launch(cfg.with_run(transport="inproc"), tmp_path / "inproc")
    summary = launch(cfg.with_run(transport="zenoh"), tmp_path / "zenoh")
    a = records(tmp_path / "inproc" / "generations.jsonl")
    assert len(a) == n and a == records(tmp_path / "zenoh" / "generations.jsonl")
    assert summary["runs"][0]["transport"]["dropped"] == {}


def test_local_robots_use_their_worlds_router_and_the_launchers_router_still_sees_them(tmp_path, reaper):
    """The world hosts its robots' router (pega world --listen), joined to the launcher's: the
    robots connect there, and their records still reach a subscriber on the launcher's router."""
    cfg = fast_config(robots=2, generations=1, seed=2, colony="hop")
    with zenoh_colony(cfg, tmp_path, reaper) as (colony, tap, start):
        start()
        world, robots = colony.running[0]

        def arg(p, name):
            return p.args[p.args.index(name) + 1]

        listen = arg(world, "--listen")
        assert listen != colony.endpoint and arg(world, "--connect") == colony.endpoint
        assert [arg(r, "--connect") for r in robots] == [listen, listen]
        assert tap.wait_for(lambda r: r["robot"] == 1)
        assert colony.wait_run(0) == 0
    assert len(records(tmp_path / "runs" / "000" / "generations.jsonl")) == 2


def test_killed_robot_is_dropped_and_colony_finishes_without_losing_records(tmp_path, reaper):
    cfg = fast_config(robots=3, generations=4, seed=3, colony="killtest", rejoin_grace_s=0.5)
    with zenoh_colony(cfg, tmp_path, reaper) as (colony, tap, start):
        start()
        assert tap.wait_for(lambda r: r["robot"] == 2 and r["generation"] == 0)
        victim = colony.robots[2]
        os.kill(victim.pid, signal.SIGKILL)
        victim.wait()
        published_before_kill = tap.snapshot(lambda r: r["robot"] == 2)
        assert colony.wait_run() == 0
    recs = read_records(tmp_path / "runs" / "000" / "generations.jsonl")
    summary = json.loads((tmp_path / "runs" / "000" / "summary.json").read_text())
    assert summary["end"] == "done"
    assert summary["world"]["deaths"] == 1
    for rid in (0, 1):
        assert [r["generation"] for r in recs if r["robot"] == rid] == [0, 1, 2, 3]
    dead = [r for r in recs if r["robot"] == 2]
    assert len(dead) < 4
    for rec in published_before_kill:
        assert rec in dead, "a record robot 2 published before dying is missing from the file"


def _garbage(n_bits: int) -> list[tuple[str, bytes]]:
    good_status = {"run": 0, "robot": 1, "pid": 1, "generation": 0, "t_sim": 1.0, "fitness": 50.0,
                   "best_fitness": 50.0, "bits": "0" * n_bits, "best_bits": "0" * n_bits,
                   "partner": None, "event": "none", "seek_s": None, "retransmits": 0, "frames_bad": 0}

    def act(**over):
        base = {"r": 1, "t": -1, "a": 0, "b": False, "x": None, "p": 0, "s": None}
        return msgpack.packb({**base, **over})

    c = "badinput"
    return [
        (keys.act(c, 1), b"\xc1\xc1 not msgpack"),
        (keys.act(c, 1), msgpack.packb([1, 2, 3])),
        (keys.act(c, 1), act(a="forward")),
        (keys.act(c, 1), act(t=10**9)),
        (keys.act(c, 1), act(t=-1)),
        (keys.act(c, 1), act(r=0)),
        (keys.act(c, 99), act(r=99)),
        (keys.act(c, 1), act(t=-1, s={**good_status, "bits": "0" * (n_bits + 3)})),
        (keys.act(c, 1), act(t=-1, s={**good_status, "fitness": math.nan})),
        (keys.act(c, 1), act(t=-1, s={**good_status, "fitness": 140.0})),
        (keys.senses(c, 0), b"garbage"),
        (keys.senses(c, 0), msgpack.packb({"t": 5, "s": {0: {"t": 5, "ir": [True], "li": 0}}})),
        (keys.senses(c, 0), msgpack.packb({"t": 5, "s": {0: {"t": 5, "ir": [1, 0], "li": 9, "bu": False,
                                                             "be": [False, False], "rx": [], "tb": False}}})),
        (keys.senses(c, 0), msgpack.packb({"t": 5, "s": [1, 2]})),
        (keys.status(c, 1), b"\x00\x01"),
        (keys.end(c), b"not an end"),
        (keys.alive(c, 42), b""),
    ]


def test_bad_messages_are_dropped_counted_and_change_nothing(tmp_path, reaper):
    cfg = fast_config(robots=2, generations=3, seed=9, colony="badinput")
    launch(cfg.with_run(transport="inproc"), tmp_path / "clean")
    out = tmp_path / "dirty"
    with zenoh_colony(cfg, out, reaper) as (colony, tap, start):
        start()
        assert tap.wait_for(lambda r: r["generation"] == 0)
        for key, payload in _garbage(8) * 5:
            colony.session.put(key, payload)
        assert colony.wait_run() == 0
        assert all(p.poll() is not None and p.returncode == 0 for p in colony.procs)
    assert records(out / "runs" / "000" / "generations.jsonl") == records(tmp_path / "clean" / "generations.jsonl")
    dropped = json.loads((out / "runs" / "000" / "summary.json").read_text())["transport"]["dropped"]
    for kind in ("not_msgpack", "not_a_map", "bad_field", "wrong_tick", "wrong_robot", "unknown_robot",
                 "bad_bits", "bad_fitness"):
        assert dropped.get(kind, 0) >= 1, f"no {kind} counted: {dropped}"
    robot0_log = (out / "logs" / "robot-000-000.log").read_text()
    assert "dropped a message" in robot0_log
    assert robot0_log.count("(not_msgpack)") == 1, "each kind is logged once, then only counted"


def test_recorded_states_are_the_same_on_both_transports(tmp_path):
    from pega.services.records import read_states

    cfg = fast_config(robots=2, generations=2, seed=4, colony="rec", record_every=25)
    launch(cfg.with_run(transport="inproc"), tmp_path / "i")
    launch(cfg.with_run(transport="zenoh"), tmp_path / "z")

    a = read_states(tmp_path / "i" / "runs" / "000" / "states.msgpack", wall=False)
    b = read_states(tmp_path / "z" / "runs" / "000" / "states.msgpack", wall=False)
    assert len(a) > 10 and a == b
    assert all(s["tick"] % 25 == 0 for s in a)
    assert {len(r) for s in a for r in s["robots"]} == {9}


def test_parallel_zenoh_runs_give_the_records_of_serial_inproc_runs(tmp_path):
    cfg = fast_config(robots=2, generations=2, seed=13, runs=3, colony="lanes")
    launch(cfg.with_run(transport="inproc"), tmp_path / "serial")
    summary = launch(cfg.with_run(transport="zenoh"), tmp_path / "lanes", jobs=2)
    assert summary["failed_runs"] == []
    assert records(tmp_path / "lanes" / "generations.jsonl") == records(tmp_path / "serial" / "generations.jsonl")
