"""Shared fixtures: small, fast colony configurations and process clean-up by PID."""

from __future__ import annotations

import json
import os
import signal
import threading
from contextlib import contextmanager
from pathlib import Path

import pytest

from pega_core.tasks import get_task
from services import keys, wire
from services.config import ColonyConfig, from_dict, to_toml

FAST = {"brain": {"eval_s": 8.0, "seek_s": 20.0}}


def fast_config(**run) -> ColonyConfig:
    """A colony whose generations last ~10-30 simulated seconds, for tests."""
    data = {k: dict(v) for k, v in FAST.items()}
    data["run"] = {"state_hz": 20.0, **run}
    return from_dict(data)


def records(path: Path, drop=("pid",)) -> list[dict]:
    """Records of a generations.jsonl without the wall-clock/process fields."""
    out = []
    for line in Path(path).read_text().splitlines():
        rec = json.loads(line)
        for k in drop:
            rec.pop(k, None)
        out.append(rec)
    return out


@pytest.fixture
def reaper():
    """Collects PIDs of started processes and SIGKILLs any still alive at the end."""
    pids: list[int] = []
    yield pids
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            pass


class StatusTap:
    """Subscribes to a colony's status records; lets a test wait for a given record."""

    def __init__(self, session, colony: str, n_bits: int):
        self.cond = threading.Condition()
        self.seen: list[dict] = []
        self.n_bits = n_bits
        self.sub = session.declare_subscriber(keys.all_status(colony), self._on)

    def _on(self, sample):
        rec = wire.decode_status(sample.payload.to_bytes(), self.n_bits)
        with self.cond:
            self.seen.append(wire.record_to_dict(rec))
            self.cond.notify_all()

    def wait_for(self, pred, timeout=60.0) -> bool:
        with self.cond:
            return self.cond.wait_for(lambda: any(pred(r) for r in self.seen), timeout)

    def snapshot(self, pred=lambda r: True) -> list[dict]:
        with self.cond:
            return [dict(r) for r in self.seen if pred(r)]


@contextmanager
def zenoh_colony(cfg: ColonyConfig, out: Path, reaper: list[int], listen: str | None = None, **kw):
    """A ZenohColony (router embedded here) writing into ``out``, with a StatusTap on it.

    Yields (colony, tap, start): call ``start()`` to launch run 0; the processes are closed at exit.
    """
    from deploy.launcher import ZenohColony

    out.mkdir(parents=True, exist_ok=True)
    (out / "config.toml").write_text(to_toml(cfg))
    colony = ZenohColony(cfg, out, listen, None, view=None, **kw)
    try:
        tap = StatusTap(colony.session, cfg.run.colony, get_task(cfg.run.task).layout.n_bits)

        def start():
            colony.start_run(0)
            reaper.extend(p.pid for p in colony.procs)

        colony.reap = lambda: reaper.extend(p.pid for p in colony.procs)

        yield colony, tap, start
    finally:
        colony.close()


class StateTap:
    """Subscribes to a colony's world/state; lets a test wait for a state matching a predicate."""

    def __init__(self, session, colony: str):
        self.cond = threading.Condition()
        self.last: dict = {}
        self.sub = session.declare_subscriber(keys.state(colony), self._on)

    def _on(self, sample):
        snap = wire.decode_state(sample.payload.to_bytes())
        with self.cond:
            self.last = snap
            self.cond.notify_all()

    def wait_for(self, pred, timeout=60.0) -> bool:
        with self.cond:
            return self.cond.wait_for(lambda: bool(self.last) and pred(self.last), timeout)


@pytest.fixture
def received(monkeypatch):
    """Every string a brain accepted from a partner, as (robot, generation, partner, bits, fitness),
    captured when the generation ends; robots that learned alone are left out."""
    from pega_core.brain import Brain
    from pega_core.genome import bits_to_str

    got: list[tuple[int, int, int, str, float]] = []
    finish = Brain._finish

    def spy(self, tick):
        if self.remote is not None:
            got.append((self.id, self.generation, self.partner, bits_to_str(self.remote), self.remote_fitness))
        return finish(self, tick)

    monkeypatch.setattr(Brain, "_finish", spy)
    return got
