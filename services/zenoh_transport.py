"""The world's side of the Zenoh transport: lockstep senses out, commands in, liveliness for membership.

Each tick the world puts one sense per live robot on ``robot/<K>/sense`` and waits until every
live robot answered on ``robot/<K>/act`` for that very tick. A robot whose liveliness token
disappears stops being waited for at once. Every act that fails to decode or validate, names an
unknown robot, or answers another tick is dropped and counted by kind (logged once per kind).
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter

import zenoh

from pega_core.interface import Command, GenerationRecord, Sense

from . import keys, wire
from .bus import BLOCK

log = logging.getLogger("pega.world")


class DropCounter:
    """Counts dropped messages by kind; logs the first of each kind."""

    def __init__(self, logger: logging.Logger):
        self.counts: Counter[str] = Counter()
        self._log = logger
        self._lock = threading.Lock()

    def drop(self, kind: str, detail: str = "") -> None:
        with self._lock:
            self.counts[kind] += 1
            first = self.counts[kind] == 1
        if first:
            self._log.warning("dropped a message (%s) %s; further ones of this kind are only counted",
                              kind, detail)


class ZenohTransport:
    """Lockstep exchange with robot processes over a Zenoh session."""

    def __init__(self, session: zenoh.Session, colony: str, robots: int, n_bits: int,
                 deadline_s: float = 5.0):
        self.colony, self.n_bits, self.deadline_s = colony, n_bits, deadline_s
        self.expected = set(range(robots))
        self.cond = threading.Condition()
        self.alive: set[int] = set()
        self.joined: set[int] = set()
        self._dead_new: list[int] = []
        self._rejoined_new: list[int] = []
        self.deaths = 0
        self.rejoins = 0
        self.tick = -1
        self.waiting: set[int] = set()
        self.replies: dict[int, tuple[Command, GenerationRecord | None]] = {}
        self.drops = DropCounter(log)
        self.deadlines_missed = 0
        self.pubs = {rid: session.declare_publisher(keys.sense(colony, rid), congestion_control=BLOCK)
                     for rid in self.expected}
        self._subs = [
            session.declare_subscriber(keys.all_acts(colony), self._on_act),
            session.liveliness().declare_subscriber(keys.all_alive(colony), self._on_alive, history=True),
        ]

    # -- callbacks (Zenoh threads) --------------------------------------------------------------
    def _on_alive(self, sample: zenoh.Sample) -> None:
        rid = keys.robot_of(str(sample.key_expr))
        if rid not in self.expected:
            self.drops.drop("unknown_robot", str(sample.key_expr))
            return
        with self.cond:
            if sample.kind == zenoh.SampleKind.PUT:
                if rid not in self.joined:
                    self.joined.add(rid)
                    self.alive.add(rid)
                elif rid not in self.alive:
                    self.alive.add(rid)
                    self._rejoined_new.append(rid)
                    self.rejoins += 1
                    log.warning("robot %d rejoined during tick %d", rid, self.tick)
            elif rid in self.alive:
                self.alive.discard(rid)
                self._dead_new.append(rid)
                self.deaths += 1
                log.warning("robot %d died (liveliness token gone) during tick %d", rid, self.tick)
            self.cond.notify_all()

    def _on_act(self, sample: zenoh.Sample) -> None:
        try:
            key_rid = keys.robot_of(str(sample.key_expr))
            if key_rid not in self.expected:
                self.drops.drop("unknown_robot", str(sample.key_expr))
                return
            try:
                rid, tick, cmd, rec = wire.decode_act(sample.payload.to_bytes(), self.n_bits)
            except wire.BadMessage as exc:
                self.drops.drop(exc.kind, f"from robot {key_rid}: {exc.detail}")
                return
            if rid != key_rid:
                self.drops.drop("wrong_robot", f"robot {rid} on robot {key_rid}'s key")
                return
            with self.cond:
                if tick != self.tick or rid not in self.waiting:
                    self.drops.drop("wrong_tick", f"robot {rid} tick {tick} (now {self.tick})")
                    return
                self.waiting.discard(rid)
                self.replies[rid] = (cmd, rec)
                if not self.waiting:
                    self.cond.notify_all()
        except Exception as exc:  # never let a callback die silently
            self.drops.drop("internal", repr(exc))

    # -- the world's side -----------------------------------------------------------------------
    def checkpoint_brains(self) -> None:
        return None  # every robot process keeps its own checkpoint file

    def wait_joined(self, timeout_s: float, among: set[int] | None = None) -> set[int]:
        """Block until every expected robot (or every one of ``among``) declared its token, or
        the timeout; the joined set."""
        want = self.expected if among is None else set(among)
        deadline = time.monotonic() + timeout_s
        with self.cond:
            while not want <= self.joined:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self.cond.wait(left)
            return set(self.joined)

    def exchange(self, tick: int, senses: dict[int, Sense], checkpoint: bool = False,
                 ) -> dict[int, tuple[Command, GenerationRecord | None]]:
        with self.cond:
            self.tick = tick
            self.replies = {}
            self.waiting = {rid for rid in senses if rid in self.alive}
            targets = set(self.waiting)
        for rid in sorted(targets):
            self.pubs[rid].put(wire.encode_sense(senses[rid], checkpoint))
        with self.cond:
            while True:
                self.waiting &= self.alive
                if not self.waiting:
                    break
                if not self.cond.wait(self.deadline_s):
                    self.deadlines_missed += 1
                    log.warning("tick %d: still waiting for robots %s after %.1f s", tick,
                                sorted(self.waiting), self.deadline_s)
            return dict(self.replies)  # a reply that arrived before its robot died still counts

    def give_up_on(self, robots: set[int]) -> None:
        """Treat robots that never joined as dead (the world keeps their bodies as obstacles)."""
        with self.cond:
            self._dead_new.extend(sorted(robots))

    def take_dead(self) -> list[int]:
        with self.cond:
            out, self._dead_new = self._dead_new, []
            return out

    def take_rejoined(self) -> list[int]:
        with self.cond:
            out, self._rejoined_new = self._rejoined_new, []
            return out

    def wait_rejoin(self, timeout_s: float) -> bool:
        with self.cond:
            return self.cond.wait_for(lambda: bool(self._rejoined_new), timeout_s)

    def counters(self) -> dict:
        return {"dropped": dict(self.drops.counts), "deadlines_missed": self.deadlines_missed,
                "deaths": self.deaths, "rejoins": self.rejoins}

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()
        for pub in self.pubs.values():
            pub.undeclare()
