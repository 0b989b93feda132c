"""Seeded generators: one per robot and one for the world, derived from (seed, run)."""

from __future__ import annotations

import numpy as np


def world_rng(seed: int, run: int) -> np.random.Generator:
    """The world's generator for run ``run`` of a colony seeded ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(run, 0)))


def robot_rng(seed: int, run: int, robot: int) -> np.random.Generator:
    """Robot ``robot``'s own generator; independent of colony size."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(run, 1, robot)))
