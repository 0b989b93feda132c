"""The garbage collector tuned for a long-lived world (colony loop and benchmarks).

A world of N robots is hundreds of thousands of long-lived Python objects (pymunk bodies and
shapes, commands, sets), and every tick makes and drops tens of thousands of short-lived ones
(senses, commands, arrays). With the default thresholds CPython then runs a young collection
every 700 allocations and, every few hundred ticks, a full collection that walks every
long-lived object (about 60 ms at N = 10,000 on this machine, bench/scaling.py). Within
``long_lived`` the young generation is larger, and ``refreeze`` (called once the world is
built, and again after it is restored from a checkpoint) moves every object alive into the
permanent generation (``gc.freeze``), which full collections skip; both are undone when the block
ends. Nothing of a run's records depends on when the collector runs.
"""

from __future__ import annotations

import gc
from contextlib import contextmanager

YOUNG = 10_000  # allocations between young collections (CPython's default: 700)


@contextmanager
def long_lived():
    """Within the block a larger young generation; on exit the thresholds as they were and every
    object ``refreeze`` froze collectable again (so a caller's process is as it was)."""
    old = gc.get_threshold()
    gc.set_threshold(max(YOUNG, old[0]), *old[1:])
    try:
        yield
    finally:
        gc.set_threshold(*old)
        gc.unfreeze()


def refreeze(collect: bool = False) -> None:
    """Move every object alive now into the permanent generation (full collections skip it);
    ``collect``: first unfreeze and collect, so that what was frozen and has become garbage since
    (the world a checkpoint replaced: pymunk objects hold cycles) is freed, not kept to the end."""
    if collect:
        gc.unfreeze()
        gc.collect()
    gc.freeze()
