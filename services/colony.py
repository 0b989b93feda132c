"""The colony loop — the one place where a colony runs, whatever the transport.

Each tick: the world produces every live robot's Sense, the transport returns each robot's
Command (and a GenerationRecord at a generation end), the records are written in robot order,
and the world steps. Transports only move senses and commands; the same seed gives the same
records on any of them.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import Protocol

import numpy as np

from pega_core.interface import Command, GenerationRecord, Phase, Sense
from pega_core.seeds import world_rng
from world import World
from world.faults import faults_by_robot

from .config import ColonyConfig


class Transport(Protocol):
    """Moves senses to brains and commands back, for one tick."""

    def exchange(self, tick: int, senses: dict[int, Sense]) -> dict[int, tuple[Command, GenerationRecord | None]]:
        """Every live robot's reply to its sense of this tick (dead robots are left out)."""

    def take_dead(self) -> list[int]:
        """Robots found dead since the last call."""

    def take_rejoined(self) -> list[int]:
        """Dead robots that came back since the last call."""

    def counters(self) -> dict:
        """Transport counters for the summary (dropped messages by kind, deadlines missed...)."""


@dataclass
class ColonyResult:
    """What a finished run reports."""

    run: int
    robots: int
    generations: int
    ticks: int
    t_sim: float
    wall_s: float
    ticks_per_s: float
    records: int
    end: str
    first5_mean: float | None
    last5_mean: float | None
    final_best_mean: float | None
    world: dict
    channel: dict
    transport: dict
    sensor_faults: dict


def run_colony(
    cfg: ColonyConfig,
    run: int,
    transport: Transport,
    write: Callable[[GenerationRecord], None],
    on_state: Callable[[dict], None] | None = None,
    should_stop: Callable[[], bool] = lambda: False,
    record_state: Callable[[dict], None] | None = None,
) -> ColonyResult:
    """Run one colony to the end: every live robot done ("done"), the simulated-time budget
    ("budget"), the tick limit ("tick_limit"), or ``should_stop()`` ("stopped").

    ``on_state`` gets a state snapshot at most ``run.state_hz`` times per wall second (for live
    views); ``record_state`` gets one every ``run.record_every`` ticks (deterministic, for replay).
    """
    record_every = cfg.run.record_every if record_state is not None else 0
    world = World(cfg.world, cfg.run.robots, world_rng(cfg.run.seed, run))
    finished: set[int] = set()
    fitness: dict[int, list[float]] = {}
    best: dict[int, float] = {}
    state_every = 1.0 / cfg.run.state_hz if cfg.run.state_hz > 0 else float("inf")
    t0 = time.perf_counter()
    next_state = t0
    end = "done"
    n = 0
    while True:
        for rid in transport.take_dead():
            world.kill(rid)
        for rid in transport.take_rejoined():
            world.revive(rid)
        active = world.alive - finished
        if not active:
            break
        if world.tick >= cfg.max_ticks:
            end = "budget" if cfg.run.sim_minutes and not cfg.run.max_ticks else "tick_limit"
            break
        if should_stop():
            end = "stopped"
            break
        senses = {i: s for i, s in world.senses().items() if i in active}
        if record_every and world.tick % record_every == 0:
            record_state(_state(world, run, t0, finished, transport))
        replies = transport.exchange(world.tick, senses)
        commands = {}
        for rid in sorted(replies):
            cmd, rec = replies[rid]
            commands[rid] = cmd
            if rec is not None:
                rec = replace(rec, run=run)
                write(rec)
                n += 1
                fitness.setdefault(rid, []).append(rec.fitness)
                best[rid] = rec.best_fitness
            if cmd.phase == Phase.DONE:
                finished.add(rid)
        world.step(commands)
        if on_state is not None and time.perf_counter() >= next_state:
            next_state = time.perf_counter() + state_every
            on_state(_state(world, run, t0, finished, transport))
    wall = time.perf_counter() - t0
    if on_state is not None:
        on_state(_state(world, run, t0, finished, transport))
    gens = [f for f in fitness.values() if f]
    first5 = [x for f in gens for x in f[:5]]
    last5 = [x for f in gens for x in f[-5:]]
    return ColonyResult(
        run=run, robots=cfg.run.robots, generations=cfg.run.generations, ticks=world.tick,
        t_sim=round(world.tick * cfg.run.tick_s, 6), wall_s=round(wall, 3),
        ticks_per_s=round(world.tick / wall, 1) if wall > 0 else 0.0, records=n, end=end,
        first5_mean=float(np.mean(first5)) if first5 else None,
        last5_mean=float(np.mean(last5)) if last5 else None,
        final_best_mean=float(np.mean(list(best.values()))) if best else None,
        world=asdict(world.stats), channel=asdict(world.channel.stats), transport=transport.counters(),
        sensor_faults={str(k): [str(f) for f in v] for k, v in faults_by_robot(cfg.world.sensor_faults).items()},
    )


def _state(world: World, run: int, t0: float, finished: set[int], transport: Transport) -> dict:
    snap = world.snapshot()
    wall = time.perf_counter() - t0
    snap.update(run=run, t_sim=round(world.tick * world.cfg.tick_s, 3),
                tps=round(world.tick / wall, 1) if wall > 0 else 0.0,
                dead=sorted(set(world.robot_ids) - world.alive), done=sorted(finished),
                counters=transport.counters())
    return snap


def run_into(
    cfg: ColonyConfig,
    run: int,
    transport: Transport,
    out_dir,
    transport_name: str,
    on_record: Callable[[GenerationRecord], None] | None = None,
    on_state: Callable[[dict], None] | None = None,
    should_stop: Callable[[], bool] = lambda: False,
    extra: dict | None = None,
) -> dict:
    """Run one colony into its run directory: generations.jsonl as it goes, states.msgpack when
    ``run.record_every`` is set, and summary.json at the end; returns the summary."""
    from pathlib import Path

    from .records import RecordWriter, StateRecorder, write_json_atomic

    out_dir = Path(out_dir)
    writer = RecordWriter(out_dir / "generations.jsonl")
    recorder = StateRecorder(out_dir / "states.msgpack") if cfg.run.record_every else None

    def write(rec: GenerationRecord) -> None:
        writer.write(rec)
        if on_record is not None:
            on_record(rec)

    try:
        result = run_colony(cfg, run, transport, write, on_state=on_state, should_stop=should_stop,
                            record_state=recorder.write if recorder else None)
    finally:
        writer.close()
        if recorder:
            recorder.close()
    summary = asdict(result) | {"transport_name": transport_name} | (extra or {})
    write_json_atomic(out_dir / "summary.json", summary)
    return summary
