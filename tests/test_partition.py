"""A partition: two robots of a colony, alone in a network namespace, lose their link for 5 s.

Namespace A holds the router, the world and robots 0 and 1, namespace B robots 2 and 3 (`pega
robots`), joined by a veth pair (the ``two_hosts`` fixture: 10.77.x addresses exist only inside
the two namespaces the test makes; skipped where namespaces cannot be made). Once every robot has
finished a generation the test takes B's end of the link down, and up again 5 s later. The world
must mark robots 2 and 3 dead within 2 s of the cut, robots 0 and 1 must go on meanwhile, and 2 and
3 must rejoin within 2 s of the link coming back and carry on with their own strings; the run ends
normally with every generation of every robot recorded exactly once.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

import pytest

from pega.core.config import BrainConfig

from .conftest import ip

ROBOTS, GENERATIONS, SEED = 4, 12, 5
CUT_OFF = (2, 3)
CUT_S, LIMIT_S = 5.0, 2.0
TICK_S = 0.1
# long generations (~50 s simulated): robots 0 and 1 must not finish the run while 2 and 3 are away.
# 12 of them (20 before, 30 before that): with 20, both cores busy elsewhere, the cut came at 9.4 s
# and the run ended at 68.5 s (12,293 ticks); on an idle machine (2026-12-21) at 5.3 s and 37.9 s,
# ~1.6 s a generation. With 12 the run ends ~20 s after the cut when idle (~36 s loaded), still
# three times the 5 s partition and its 2 s limit, and leaves the cut-off robots ~9 generations
# after they rejoin
# best_kept = "max": the checks below follow a best that only ever rises (the partition is the subject here)
TOML = f"[brain]\neval_s = 30.0\nseek_s = 30.0\nbest_kept = \"max\"\n[run]\nstate_hz = 5.0\ntick_s = {TICK_S}\n"
MEMBERSHIP = re.compile(r"^(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3}) world: robot (\d+) (died|rejoined)\b"
                        r".* during tick (-?\d+)$", re.M)


def _membership(log: Path) -> list[tuple[float, int, str, int]]:
    """(wall time, robot, 'died' or 'rejoined', tick) of each membership line of the world's log."""
    text = log.read_text() if log.exists() else ""
    return [(datetime.strptime(stamp, "%Y-%m-%d %H:%M:%S,%f").timestamp(), int(rid), what, int(tick))
            for stamp, rid, what, tick in MEMBERSHIP.findall(text)]


def _robots_recorded(path: Path) -> set[int]:
    """Robots with at least one record in a generations.jsonl being written."""
    out = set()
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                out.add(json.loads(line)["robot"])
            except json.JSONDecodeError:  # the line being written
                pass
    return out


def _wait(pred, timeout: float, procs, what: str):
    """Poll ``pred()`` every 20 ms until it is true; fail after ``timeout`` s or if a process ended."""
    deadline = time.monotonic() + timeout
    while True:
        if pred():
            return
        ended = [(p.args[3:], p.returncode) for p in procs if p.poll() is not None]
        assert not ended, f"waiting for {what}: a process ended: {ended}"
        assert time.monotonic() < deadline, f"{what}: not within {timeout} s"
        time.sleep(0.02)


def _follows(prev: dict, nxt: dict, fallback: str = BrainConfig().fallback) -> bool:
    """Whether ``nxt``'s string is one the PEGA operator can make from ``prev``'s by the event
    ``prev`` reports (none: the same string; mutation: one bit flipped; best_bit: one bit copied
    from the best string; crossover: one half of the string kept, the other from the partner).
    Under ``fallback`` = "revert", a robot whose evaluated string was worse than its best varies
    the best one (pega_core.operator.base_for); under "rerun" it runs the best one unchanged
    (event "fallback"), and otherwise varies the string it evaluated."""
    a, b, best = prev["bits"], nxt["bits"], prev["best_bits"]
    if prev["event"] == "fallback":
        return b == best
    if fallback == "revert" and prev["best_fitness"] > prev["fitness"]:
        a = best
    diff = [i for i in range(len(a)) if a[i] != b[i]]
    half = len(a) // 2
    return {"none": not diff,
            "mutation": len(diff) == 1,
            "best_bit": len(diff) <= 1 and all(b[i] == best[i] for i in diff),
            "crossover": all(i >= half for i in diff) or all(i < half for i in diff)}[prev["event"]]


def _stop(procs) -> None:
    """Interrupt processes still running (they stop their own children), wait a little for them."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            pass  # the reaper kills it


@pytest.mark.serial  # wall-clock limits (2 s): run alone, after the parallel part of `make test`
def test_robots_cut_off_for_5_s_are_dead_meanwhile_and_rejoin_with_their_strings(tmp_path, two_hosts, reaper):
    hosts = two_hosts
    cfg_file = tmp_path / "partition.toml"
    cfg_file.write_text(TOML)
    ep = f"tcp/{hosts.addr_a}:7447"
    out = tmp_path / "run"
    ids = ",".join(map(str, CUT_OFF))
    t_start = time.monotonic()
    world_side = subprocess.Popen(
        ["ip", "netns", "exec", hosts.a, sys.executable, "-m", "pega.cli", "run", "--config", str(cfg_file),
         "--robots", str(ROBOTS), "--generations", str(GENERATIONS), "--seed", str(SEED), "--colony", "split",
         "--listen", ep, "--remote-ids", ids, "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    reaper.append(world_side.pid)
    world_log = out / "logs" / "world-000.log"
    procs = [world_side]
    try:
        # the launcher answers `pega robots` once its router is up, before it starts the world
        _wait(world_log.exists, 60, procs, "the world process")
        robot_side = subprocess.Popen(
            ["ip", "netns", "exec", hosts.b, sys.executable, "-m", "pega.cli", "robots", "--connect", ep,
             "--colony", "split", "--ids", ids, "--idle", "3"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        reaper.append(robot_side.pid)
        procs.append(robot_side)
        _wait(lambda: _robots_recorded(out / "runs" / "000" / "generations.jsonl") == set(range(ROBOTS)),
              60, procs, "a first generation of every robot")
        t_under_way = time.monotonic() - t_start
        t_cut = time.time()
        res = ip("-n", hosts.b, "link", "set", hosts.dev_b, "down")
        assert res.returncode == 0, res.stderr
        _wait(lambda: {r for _, r, what, _ in _membership(world_log) if what == "died"} >= set(CUT_OFF),
              CUT_S, procs, "robots 2 and 3 marked dead")
        time.sleep(max(0.0, t_cut + CUT_S - time.time()))  # the partition itself, not a synchronisation
        t_up = time.time()
        res = ip("-n", hosts.b, "link", "set", hosts.dev_b, "up")
        assert res.returncode == 0, res.stderr
        _wait(lambda: {r for _, r, what, _ in _membership(world_log) if what == "rejoined"} >= set(CUT_OFF),
              10, procs, "robots 2 and 3 back")
        _, err_a = world_side.communicate(timeout=120)
        t_world_end = time.monotonic() - t_start
        _, err_b = robot_side.communicate(timeout=30)
    finally:
        _stop(procs)
    assert world_side.returncode == 0, err_a
    assert robot_side.returncode == 0, err_b
    summary = json.loads((out / "runs" / "000" / "summary.json").read_text())
    assert summary["end"] == "done"
    assert (summary["transport"]["deaths"], summary["transport"]["rejoins"]) == (len(CUT_OFF), len(CUT_OFF))

    # marked dead within 2 s of the cut and back within 2 s of the link coming up; nobody else left
    # before the run's end (when every robot leaves)
    events = [e for e in _membership(world_log) if e[3] < summary["ticks"] - 1]
    died = [(t, r, tick) for t, r, what, tick in events if what == "died"]
    back = [(t, r, tick) for t, r, what, tick in events if what == "rejoined"]
    print(f"dead after {[(r, round(t - t_cut, 3)) for t, r, _ in died]} s, "
          f"back after {[(r, round(t - t_up, 3)) for t, r, _ in back]} s; "
          f"{summary['ticks']} ticks; cut at {t_under_way:.1f} s, run over at {t_world_end:.1f} s, "
          f"test {time.monotonic() - t_start:.1f} s")
    assert sorted(r for _, r, _ in died) == sorted(r for _, r, _ in back) == list(CUT_OFF)
    for t, r, _ in died:
        assert t - t_cut <= LIMIT_S, f"robot {r} marked dead {t - t_cut:.3f} s after the cut"
    for t, r, _ in back:
        assert 0 <= t - t_up <= LIMIT_S, f"robot {r} back {t - t_up:.3f} s after the link came up"

    recs = [json.loads(line) for line in (out / "generations.jsonl").read_text().splitlines()]
    mine = {rid: sorted((r for r in recs if r["robot"] == rid), key=lambda r: r["generation"])
            for rid in range(ROBOTS)}
    # every generation of every robot, once
    assert len(recs) == len({(r["robot"], r["generation"]) for r in recs}) == ROBOTS * GENERATIONS
    for rid, rs in mine.items():
        assert [r["generation"] for r in rs] == list(range(GENERATIONS)), rid

    # simulated time while 2 and 3 were away (a record's t_sim is the end of the tick it came in)
    gone_from = (max(tick for *_, tick in died) + 1) * TICK_S
    back_at = (min(tick for *_, tick in back) + 1) * TICK_S
    for rid in set(range(ROBOTS)) - set(CUT_OFF):  # the others went on: generations ended meanwhile
        assert any(gone_from < r["t_sim"] <= back_at for r in mine[rid]), f"robot {rid} stood still"
    for rid in CUT_OFF:
        rs = mine[rid]
        before = [r for r in rs if r["t_sim"] <= gone_from + 1e-9]
        after = [r for r in rs if r["t_sim"] > back_at]
        assert before and after and len(before) + len(after) == GENERATIONS, rid  # none while away
        last, first = before[-1], after[0]
        # the same robot process carried on: the next generation, a string the operator made from its
        # last one, its best string kept (or replaced by a fitter one it has just evaluated)
        assert first["pid"] == last["pid"]
        assert first["generation"] == last["generation"] + 1
        assert _follows(last, first), (last, first)
        assert first["best_fitness"] >= last["best_fitness"]
        if first["best_fitness"] == last["best_fitness"]:
            assert first["best_bits"] == last["best_bits"]
        else:
            assert (first["best_bits"], first["best_fitness"]) == (first["bits"], first["fitness"])
    for rid, rs in mine.items():  # and every robot's string went on like that all along
        for prev, nxt in zip(rs, rs[1:]):
            assert _follows(prev, nxt), (rid, prev, nxt)
