"""The compiled loops of the vectorised path (world/kernels.py).

The scalar sensors stay the reference: tests/test_world_scaling.py and tests/test_noise_model.py
check every reading, link, collision and record of the vectorised path (whose loops these are)
against them, at several N, with noise on, across deaths and checkpoint restores. Here: the
neighbour grid against brute force, on point sets the colony rarely makes, and that those tests
really ran compiled code.
"""

from __future__ import annotations

import numpy as np
import pytest

from pega.core.interface import Action, Command
from pega.world import World, WorldConfig
from pega.world import kernels
from pega.world.arena import config_for_density


def _brute(P: np.ndarray, Q: np.ndarray, reach: float, same: bool) -> set[tuple[int, int]]:
    d2 = ((Q[None, :, :] - P[:, None, :]) ** 2).sum(-1)
    hit = d2 <= reach * reach
    if same:
        np.fill_diagonal(hit, False)
    return set(zip(*np.nonzero(hit)))


@pytest.mark.parametrize("n,m,spread,reach", [
    (0, 5, 1.0, 0.5), (5, 0, 1.0, 0.5), (1, 1, 0.0, 0.1),  # empty sets, one point on one point
    (300, 300, 10.0, 0.7), (300, 40, 10.0, 2.5),  # a colony and its boxes
    (200, 200, 1e5, 0.3),  # far more cells a side than the grid holds: wider cells, same pairs
    (400, 400, 2.0, 5.0),  # reach beyond the spread: every pair
])
def test_pairs_within_finds_every_pair_brute_force_finds(n, m, spread, reach):
    rng = np.random.default_rng(n + m)
    P = rng.random((n, 2)) * spread
    Q = P.copy() if n == m else rng.random((m, 2)) * spread - spread / 4  # Q's grid need not cover P
    same = n == m
    src, dst, dx, dy, d, indptr = kernels.pairs_within(P, Q, reach, same)
    assert set(zip(src.tolist(), dst.tolist())) == _brute(P, Q, reach, same)
    assert len(set(zip(src.tolist(), dst.tolist()))) == len(src), "a pair twice"
    assert np.all(np.diff(src) >= 0) and len(indptr) == n + 1 and indptr[-1] == len(src)
    assert all(np.all(src[indptr[i]:indptr[i + 1]] == i) for i in range(n))
    if len(src):  # the offsets and distances are the numbers numpy gives
        assert np.array_equal(dx, Q[dst, 0] - P[src, 0]) and np.array_equal(dy, Q[dst, 1] - P[src, 1])
        assert np.array_equal(d, np.sqrt(dx * dx + dy * dy))


def test_pairs_within_puts_duplicate_points_in_pairs_both_ways():
    P = np.array([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]])
    src, dst, *_ = kernels.pairs_within(P, P, 0.1, True)
    assert sorted(zip(src.tolist(), dst.tolist())) == [(i, j) for i in range(3) for j in range(3) if i != j]


def test_a_vectorised_world_runs_the_compiled_loops():
    """What the vectorised-path tests check is these kernels, compiled, not a Python fallback."""
    cfg = config_for_density(WorldConfig(), 40, 2.0)
    w = World(cfg, 40, np.random.default_rng(2))
    w.scalar_max = 0
    for t in range(6):
        cmds = {i: Command(Action.FORWARD if i % 2 else Action.LEFT, beacon=True, tx=b"hi" if t == 0 else None)
                for i in w.senses()}
        w.step(cmds)
    for kernel in (kernels.pairs_within, kernels.ir_hits, kernels.segments_blocked, kernels.beacon_cones,
                   kernels.contact_gaps,
                   kernels.link_cones, kernels.cos_sin):
        assert kernel.signatures, f"{kernel.__name__} never ran compiled"


def test_warm_kernels_loads_every_kernel_a_colony_calls_before_its_first_loop():
    """In a fresh process (no kernel loaded yet): after warm_kernels, every compiled loop of
    world/kernels.py has a compiled signature, whatever the colony's arena; robots too big for
its world load nothing."""
    import subprocess
    import sys

    code = (
        "from numba.core.registry import CPUDispatcher\n"
        "from pega.world import WorldConfig, kernels\n"
        "from pega.world.arena import config_for_density\n"
        "from pega.world.warm import warm_kernels\n"
        "jits = {k: v for k, v in vars(kernels).items() if isinstance(v, CPUDispatcher)}\n"
        "assert not warm_kernels(WorldConfig(robot_radius=1.0))\n"
        "assert not any(v.signatures for v in jits.values())\n"
        "assert warm_kernels(config_for_density(WorldConfig(), 64, 2 / 9))\n"
        "cold = sorted(k for k, v in jits.items() if not v.signatures and not k.startswith('_'))\n"
        "print(len(jits), cold)\n"
    )
    got = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert got.returncode == 0, got.stderr
    count, cold = got.stdout.split(maxsplit=1)
    assert int(count) >= 7 and cold.strip() == "[]", got.stdout


def test_cos_sin_are_the_bits_of_pythons_math():
    """The motors' headings: the compiled cos and sin must be the C library's, as math's, bit for
    bit (the scalar path drives with math.cos / math.sin), also far from [-pi, pi)."""
    import math

    rng = np.random.default_rng(4)
    a = np.concatenate([rng.uniform(-4, 4, 20000), rng.uniform(-1e4, 1e4, 20000), [0.0, -0.0, math.pi, 1e-300]])
    c, s = kernels.cos_sin(a)
    assert c.tolist() == [math.cos(x) for x in a.tolist()] and s.tolist() == [math.sin(x) for x in a.tolist()]
