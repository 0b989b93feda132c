"""Helpers for tests that set exact geometric situations in a World."""

from __future__ import annotations

import numpy as np

from pega.world import World, WorldConfig


def far_corner_light(light) -> bool:
    return light[0] > 2.0 and light[1] > 2.0


def make_world(n: int, *, light_ok=far_corner_light, **cfg_kw) -> World:
    """A world of n robots (no boxes unless asked) whose lamp satisfies light_ok (first such seed)."""
    cfg_kw.setdefault("obstacles", 0)
    cfg = WorldConfig(**cfg_kw)
    for seed in range(1000):
        w = World(cfg, n, np.random.default_rng(seed))
        if light_ok(w.light):
            return w
    raise AssertionError("no seed gives a suitable lamp position")  # pragma: no cover


def place(w: World, i: int, x: float, y: float, angle: float = 0.0) -> None:
    """Put robot i at (x, y) with heading ``angle``, at rest."""
    body = w.bodies[i]
    body.position = (x, y)
    body.angle = angle
    body.velocity = (0.0, 0.0)
    body.angular_velocity = 0.0
    w.space.reindex_shapes_for_body(body)
