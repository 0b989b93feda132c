"""Many colonies' runs on one pool: the cells of `pega reproduce`, `sweep` and `ablate`.

A cell is one configuration and its directory (a normal `pega run` directory). ``run_cells``
runs every unfinished run of every cell. Inproc with ``jobs`` > 1, all runs go to **one** pool of
``jobs`` spawned processes, in cell order, with no barrier between cells: while the last runs
of one cell finish, the next cell's runs already use the free cores, and each worker imports
the stack once instead of once per cell. Every run writes its own run directory exactly as
``launch`` does, so a run's records do not depend on the pool (tests/test_cells.py). Otherwise
(one job, or the zenoh transport) each cell goes through ``launch`` in turn.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

from pega.deploy.processes import pool_context
from pega.schemas.config import ColonyConfig, ConfigError, to_toml


@dataclass(frozen=True, slots=True)
class Cell:
    """One colony configuration to run into ``out``; ``resume`` keeps its finished runs."""

    label: str
    cfg: ColonyConfig
    out: Path
    resume: bool = True


def pooled(cells: Sequence[Cell], jobs: int) -> bool:
    """Do ``cells`` run on one shared pool (inproc, more than one job)?"""
    return jobs > 1 and all(c.cfg.run.transport == "inproc" for c in cells)


def run_cells(cells: Sequence[Cell], jobs: int, on_done: Callable[[Cell, dict, float], None] | None = None,
              on_run: Callable[[], None] | None = None) -> None:
    """Run every cell; ``on_done(cell, merged summary, wall s since the previous cell ended)``
    is called as each cell's last run ends (in cell order), ``on_run()`` after every run.

    On an exception or KeyboardInterrupt the queued runs are cancelled, the runs already finished
    are merged into their cells' summaries (so a resume keeps them), and the exception goes on.
    Every run's arena is laid out first (``check_layouts``): a cell that cannot hold its layout
    stops the command before any run starts."""
    from pega.deploy.launcher import launch

    check_layouts(cells)
    last = time.perf_counter()
    if not pooled(cells, jobs):
        for c in cells:
            summary = launch(c.cfg, c.out, jobs=jobs, resume=c.resume)
            now = time.perf_counter()
            if on_done is not None:
                on_done(c, summary, now - last)
            last = now
        return
    _run_pooled(cells, jobs, on_done, on_run, last)


def check_layouts(cells: Sequence[Cell]) -> None:
    """ConfigError (one line, naming the cell and run) unless every run of every cell can lay out
    its arena (deploy.runner.check_layout: the draws each run's world will make)."""
    from pega.deploy.runner import check_layout

    for c in cells:
        try:
            check_layout(c.cfg)
        except ConfigError as exc:
            raise ConfigError(f"{c.label}: {exc}") from None


def _run_pooled(cells, jobs, on_done, on_run, last: float) -> None:
    from pega.deploy.launcher import prepare, run_inproc_one, write_summary

    left: dict[int, int] = {}  # cell index -> runs still running or queued
    merged: set[int] = set()
    t0 = time.perf_counter()
    next_done = 0

    def finish_ready() -> None:  # merge and announce, in cell order, every cell whose runs all ended
        nonlocal next_done, last
        while next_done < len(cells) and left.get(next_done, 0) == 0:
            c = cells[next_done]
            summary = write_summary(c.cfg, c.out, t0, [])
            merged.add(next_done)
            now = time.perf_counter()
            if on_done is not None:
                on_done(c, summary, now - last)
            last = now
            next_done += 1

    todo = [prepare(c.cfg, c.out, c.resume) for c in cells]  # a bad directory fails before any run starts
    pool = ProcessPoolExecutor(jobs, mp_context=pool_context())
    futures: dict = {}
    try:
        for i, (c, runs) in enumerate(zip(cells, todo)):
            left[i] = len(runs)
            text = to_toml(c.cfg)
            for r in runs:
                futures[pool.submit(run_inproc_one, text, r, str(c.out), None, c.resume)] = i
        finish_ready()
        pending = set(futures)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                f.result()
                left[futures[f]] -= 1
                if on_run is not None:
                    on_run()
            finish_ready()
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        for i in left:
            if i not in merged:
                write_summary(cells[i].cfg, cells[i].out, t0, [])
        raise
    pool.shutdown(wait=True)
