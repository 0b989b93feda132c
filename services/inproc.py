"""The in-process transport: every brain is an object in the world's process."""

from __future__ import annotations

import os
from dataclasses import replace

from pega.core.brain import Brain
from pega.core.interface import Command, GenerationRecord, Sense
from pega.core.seeds import robot_rng

from pega.schemas.config import ColonyConfig


class InprocTransport:
    """Calls each robot's Brain directly; records get this process's pid."""

    def __init__(self, cfg: ColonyConfig, run: int, brains: dict[int, bytes] | None = None):
        """``brains``: the snapshots of a checkpoint to start from (see ``checkpoint_brains``)."""
        if brains is not None:
            self.brains = {int(i): Brain.restore(b, int(i), cfg.brain) for i, b in brains.items()}
        else:
            self.brains = {i: Brain(i, cfg.brain, robot_rng(cfg.run.seed, run, i))
                           for i in range(cfg.run.robots)}
        self.pid = os.getpid()
        self._saved: dict[int, bytes] | None = None

    def exchange(self, tick: int, senses: dict[int, Sense], checkpoint: bool = False,
                 ) -> dict[int, tuple[Command, GenerationRecord | None]]:
        if checkpoint:
            self._saved = {i: b.snapshot() for i, b in self.brains.items()}
        out = {}
        for rid, sense in senses.items():
            cmd, rec = self.brains[rid].step(sense)
            out[rid] = (cmd, None if rec is None else replace(rec, pid=self.pid))
        return out

    def checkpoint_brains(self) -> dict[int, bytes] | None:
        return self._saved

    def take_dead(self) -> list[int]:
        return []

    def take_rejoined(self) -> list[int]:
        return []

    def wait_rejoin(self, timeout_s: float) -> bool:
        return False  # brains in this process never die

    def counters(self) -> dict:
        return {}
