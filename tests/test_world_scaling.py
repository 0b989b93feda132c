"""The world's vectorised fast path (world/sensors_vector.py) against its scalar definitions
(world/sensors_scalar.py).

Large colonies take every sensor reading and IR link from numpy arrays (pymunk.batch poses, grid
pairs, compiled ray casts: world.kernels); small ones (<= World.scalar_max live robots) from the scalar
definitions, one robot at a time with exact pymunk queries. Both must take the same decisions,
so the fast path is checked against the scalar one on dense random scenes, on placed scenes with
robots exactly at the thresholds, with a huge decision margin (most decisions then go through the
exact fallbacks), and over whole trajectories; and every test of test_world.py and
test_ir_link.py is run once more with the fast path forced (their own run uses the scalar path,
as their colonies are small).
"""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np
import pytest

import pega.world.geometry as geometry
import pega.world.sim as sim
from pega.core.interface import Action, Command
from pega.world import World, WorldConfig
from pega.world.arena import config_for_density
from pega.world.ir_link import Channel

from . import test_ir_link as _ir_link_tests
from . import test_world as _world_tests
from .world_helpers import place


def _readings(s) -> tuple:
    return (s.ir_left, s.ir_right, s.light, s.bumper, s.beacon_left, s.beacon_right)


def fast_vs_scalar(w: World, max_sources: int = 60) -> None:
    """The fast senses() and links of the current state equal the scalar definitions' (links
    from every live robot as a transmitter, or from ``max_sources`` of them)."""
    w.scalar_max = 0
    w.senses()  # this loop's IR noise draws: the per-robot IR thresholds both paths then read
    # the sensors as the thresholds and otherwise perfect sensors read them (before the missed
    # and false detections, which the world draws for both paths alike after them)
    fast = {i: _readings(s) for i, s in w._true_senses().items()}
    assert fast == w.scalar.readings()
    assert w.scalar.ir_thr is None or len(set(w.scalar.ir_thr.ravel().tolist())) > 1
    for i, s in fast.items():
        assert all(type(v) is bool for k, v in enumerate(s) if k != 2) and type(s[2]) is int
    P, A, _ = w.vector.read_poses()
    sources = sorted(w.alive)[::max(1, len(w.alive) // max_sources)]
    links = w.vector.links(w.vector.neighbours(P), A, sources)
    for src in sources:
        want = {j for j in w.alive if j != src and w.scalar.dist(src, j) < w.cfg.link_range and w.linked(src, j)}
        assert links[src] == want, f"links of {src}"


def random_commands(rng: np.random.Generator, ids, p_beacon=0.4, p_tx=0.15) -> dict[int, Command]:
    cmds = {}
    for i in ids:
        action = int(rng.choice(4, p=[0.55, 0.15, 0.15, 0.15]))
        tx = bytes(rng.integers(0, 256, size=int(rng.integers(1, 9))).tolist()) if rng.random() < p_tx else None
        cmds[i] = Command(action, beacon=bool(rng.random() < p_beacon), tx=tx)
    return cmds


# --------------------------------------------------------------------------- dense random runs


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fast_path_matches_scalar_over_a_dense_run(seed):
    """40 robots in 3 x 3 m (4.4 per m²) with 3 boxes bump, beacon and transmit; some die."""
    w = World(WorldConfig(bit_error_rate=0.01), 40, np.random.default_rng(seed))
    w.scalar_max = 0
    rng = np.random.default_rng(100 + seed)
    for t in range(60):
        if t in (20, 35):
            w.kill(int(rng.integers(0, 40)))
        fast_vs_scalar(w)
        w.step(random_commands(rng, w.alive))
    assert w.stats.collisions > 0, "no contacts: the test proves little about the bumper"


def test_fast_path_matches_scalar_at_constant_density():
    cfg = config_for_density(WorldConfig(), 200, 2.0)
    w = World(cfg, 200, np.random.default_rng(7))
    rng = np.random.default_rng(8)
    for _ in range(15):
        fast_vs_scalar(w)
        w.step(random_commands(rng, w.alive))


@pytest.mark.parametrize("seed", range(6))
def test_fast_path_matches_scalar_on_placed_scenes(seed):
    """Random placements, overlaps and wall contacts allowed, plus pairs set exactly at the
    thresholds (IR gap, beacon and link range, cone and facing edges, light quadrant edges)."""
    cfg = WorldConfig(obstacles=4)
    w = World(cfg, 30, np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 50)
    r, W = cfg.robot_radius, cfg.arena_w
    for i in range(30):
        place(w, i, *rng.uniform(0.02, W - 0.02, 2), float(rng.uniform(-20, 20)))
    # exact-threshold pairs built on robots 0..9
    x0, y0, h0 = w.pose(0)
    a = h0 + math.radians(cfg.ir_angle_deg + cfg.ir_cone_deg)
    d = 2 * r + cfg.ir_threshold  # IR: surface gap exactly at the threshold on a cone edge ray
    place(w, 1, x0 + d * math.cos(a), y0 + d * math.sin(a), 0.3)
    x2, y2, h2 = w.pose(2)
    for k, dist, rel in ((3, cfg.beacon_range, cfg.beacon_centre_deg + cfg.beacon_half_deg),
                         (4, cfg.link_range, cfg.link_facing_deg), (5, cfg.beacon_range, 0.0)):
        b = h2 + math.radians(rel)
        px, py = x2 + dist * math.cos(b), y2 + dist * math.sin(b)
        place(w, k, px, py, b + math.pi - math.radians(cfg.link_facing_deg))
    x6, y6, _ = w.pose(6)
    to_light = math.atan2(w.light[1] - y6, w.light[0] - x6)
    place(w, 6, x6, y6, to_light - math.pi / 4)  # light exactly on the FRONT / LEFT edge
    beacons = {i: Command(Action.STOP, beacon=bool(rng.random() < 0.7)) for i in range(30)}
    w.commands.update(beacons)
    fast_vs_scalar(w)


def test_fast_path_with_a_huge_margin_goes_through_the_exact_fallbacks(monkeypatch):
    """EPS = 4 cm: most decisions are 'too close to call' and retaken by the scalar definitions;
    the readings must not change, and every fallback must have been used."""
    monkeypatch.setattr(geometry, "EPS", 0.04)
    w = World(WorldConfig(), 40, np.random.default_rng(4))
    w.scalar_max = 0
    rng = np.random.default_rng(5)
    for _ in range(40):
        fast_vs_scalar(w)
        w.step(random_commands(rng, w.alive, p_beacon=0.6, p_tx=0.3))
    assert all(v > 0 for v in w.fast_stats.values()), w.fast_stats


def test_bumper_fast_path_only_while_bodies_stand_where_the_step_left_them():
    """A body moved by hand after a step: the arbiters describe the old poses, so every bumper
    comes from each_arbiter again (exactly as the scalar code would read it)."""
    w = World(WorldConfig(obstacles=0), 20, np.random.default_rng(2))
    w.scalar_max = 0
    for i in range(20):
        place(w, i, 0.3 + 0.159 * (i % 10), 0.5 + 0.5 * (i // 10), 0.0)  # rows, 1 mm overlaps
    w.step({i: Command(Action.FORWARD) for i in range(20)})
    n0 = w.fast_stats["bumper_exact"]
    fast_vs_scalar(w)
    assert w.fast_stats["bumper_exact"] == n0, "contacts after a step should need no each_arbiter"
    place(w, 0, 2.5, 2.5, 0.0)  # moved away from its neighbour: the arbiter still says touching
    fast_vs_scalar(w)
    assert w.fast_stats["bumper_exact"] >= n0 + 19


def test_revived_robot_drives_again_and_senses_like_the_scalar_path():
    w = World(WorldConfig(obstacles=0), 20, np.random.default_rng(6))
    w.scalar_max = 0
    for i in range(20):
        place(w, i, 0.3 + 0.159 * (i % 10), 0.5 + 0.5 * (i // 10), -math.pi / 2)
    place(w, 0, 0.3, w.cfg.robot_radius + 0.01, -math.pi / 2)  # against the bottom wall
    fwd = {i: Command(Action.FORWARD) for i in range(20)}
    for _ in range(3):
        w.step(fwd)
    w.kill(0)
    w.kill(1)
    for _ in range(3):
        w.step(fwd)
    w.revive(0)
    assert w.alive == set(range(20)) - {1} and w.stats.deaths == 2
    fast_vs_scalar(w)  # robot 0's own arbiters are a static body's: none with the wall
    before = w.pose(0)
    w.step({0: Command(Action.LEFT)})
    assert w.pose(0)[2] != before[2], "the revived robot does not turn"
    fast_vs_scalar(w)
    w.revive(0)  # already alive: nothing
    assert w.alive == set(range(20)) - {1}


# --------------------------------------------------------------------------- trajectories


def run(w: World, ticks: int, seed: int, kill_at=None):
    rng = np.random.default_rng(seed)
    trace = []
    for t in range(ticks):
        if t == kill_at:
            w.kill(3)
        s = w.senses()
        trace.append(sorted(s.items()))
        w.step(random_commands(rng, w.alive))
    poses = [(b.position.x, b.position.y, b.angle, b.velocity.x, b.velocity.y) for b in w.bodies]
    return trace, poses, asdict(w.stats), asdict(w.channel.stats), w.snapshot()


def test_fast_and_scalar_worlds_run_bit_identical_trajectories():
    cfg = config_for_density(WorldConfig(bit_error_rate=0.01), 96, 2.0)
    fast = World(cfg, 96, np.random.default_rng(11))
    fast.scalar_max = 0
    slow = World(cfg, 96, np.random.default_rng(11))
    slow.scalar_max = 10**9
    a, b = run(fast, 40, 12, kill_at=15), run(slow, 40, 12, kill_at=15)
    assert a == b


def test_determinism_at_n_256():
    cfg = config_for_density(WorldConfig(bit_error_rate=0.01), 256, 2.0)
    a = run(World(cfg, 256, np.random.default_rng(3)), 40, 4, kill_at=10)
    b = run(World(cfg, 256, np.random.default_rng(3)), 40, 4, kill_at=10)
    assert a == b
    c = run(World(cfg, 256, np.random.default_rng(5)), 40, 4, kill_at=10)
    assert c[1] != a[1]


def test_colony_shrinking_below_scalar_max_switches_paths_seamlessly():
    cfg = WorldConfig()
    one = World(cfg, 16, np.random.default_rng(9))
    ref = World(cfg, 16, np.random.default_rng(9))
    ref.scalar_max = 10**9
    rng_a, rng_b = np.random.default_rng(1), np.random.default_rng(1)
    for t in range(50):
        if 10 <= t < 16:  # 16 -> 10 live robots: crosses SCALAR_MAX = 12
            one.kill(t)
            ref.kill(t)
        assert one.senses() == ref.senses()
        one.step(random_commands(rng_a, one.alive))
        ref.step(random_commands(rng_b, ref.alive))
    assert [b.position for b in one.bodies] == [b.position for b in ref.bodies]


def test_collisions_and_snapshots_are_the_same_on_both_paths_across_deaths():
    """The vectorised path counts bumps from its bumper column and hands viewers its IR columns
    only when a snapshot asks: the counts and every snapshot (a dead robot's last IR included)
    equal the scalar path's, tick by tick."""
    worlds = [World(WorldConfig(), 30, np.random.default_rng(5)) for _ in range(2)]
    worlds[0].scalar_max, worlds[1].scalar_max = 0, 100
    rngs = [np.random.default_rng(6) for _ in worlds]
    for t in range(40):
        for w, rng in zip(worlds, rngs):
            if t in (10, 25):
                w.kill(int(rng.integers(0, 30)))
            w.senses()
            w.step(random_commands(rng, w.alive))
        if t % 3 == 0:
            fast, exact = (w.snapshot() for w in worlds)
            assert fast == exact
        assert worlds[0].stats.collisions == worlds[1].stats.collisions
    assert worlds[0].stats.collisions > 0 and len(worlds[0].alive) < 30


def test_a_checkpoint_whose_bumpers_are_a_dict_restores_them():
    """Checkpoints written before the bumpers were an array (``_bumped``: robot -> bool) resume."""
    w = World(WorldConfig(), 4, np.random.default_rng(1))
    w._bumped[[1, 3]] = True
    state = w.__getstate__() | {"_bumped": {0: False, 1: True, 3: True}}
    old = World.__new__(World)
    old.__setstate__(state)
    assert old._bumped.tolist() == [False, True, False, True]


def test_snapshot_reads_the_same_poses_as_pose():
    w = World(WorldConfig(), 30, np.random.default_rng(3))
    rng = np.random.default_rng(4)
    for _ in range(20):
        w.senses()
        w.step(random_commands(rng, w.alive))
    w.kill(5)
    snap = w.snapshot()
    for row in snap["robots"]:
        i = row[0]
        assert row[1:4] == [round(v, 4) for v in w.pose(i)]
        assert row[4:] == [int(w.commands[i].phase), i in w.alive, *w._last_ir.get(i, (False, False)),
                           bool(w.commands[i].beacon)]


# --------------------------------------------------------------------------- helpers


@pytest.mark.parametrize("n", [1, 64, 1024, 4096])
def test_config_for_density(n):
    base = WorldConfig()
    cfg = config_for_density(base, n, 2.0)
    side = math.sqrt(n / 2.0)
    assert cfg.arena_w == pytest.approx(side) and cfg.arena_h == pytest.approx(side)
    assert cfg.obstacles == round(3 * side * side / 9)
    assert cfg.robot_radius == base.robot_radius and cfg.tick_s == base.tick_s
    with pytest.raises(ValueError):
        config_for_density(base, 0, 2.0)
    with pytest.raises(ValueError):
        config_for_density(base, 4, 0.0)


def test_channel_take_each_and_busy_each_match_take_and_busy():
    ch = Channel(0.0, np.random.default_rng(0))
    ch.inbox = {1: [b"a"], 3: [b"b", b"c"]}
    ch.active = {2: object()}
    assert ch.take_each([0, 1, 2, 3]) == [(), (b"a",), (), (b"b", b"c")]
    assert ch.inbox == {}
    assert ch.take_each([1]) == [()]
    assert ch.busy_each([0, 2]) == [False, True]


def test_worlds_of_zero_and_one_robot():
    for n in (0, 1):
        w = World(WorldConfig(), n, np.random.default_rng(0))
        w.scalar_max = 0
        for _ in range(3):
            assert set(w.senses()) == set(range(n))
            w.step({i: Command(Action.FORWARD, tx=b"x") for i in range(n)})


# --------------------------------------------------------------------------- the world suites, fast


def _fast_copies(module) -> dict:
    out = {}
    for name, obj in vars(module).items():
        if name.startswith("test_") and callable(obj):
            out[f"{name}__fast"] = obj
    return out


globals().update(_fast_copies(_world_tests))
globals().update(_fast_copies(_ir_link_tests))


@pytest.fixture(autouse=True)
def _force_fast_path_for_copied_tests(request, monkeypatch):
    if request.node.originalname.endswith("__fast") or "__fast" in request.node.name:
        monkeypatch.setattr(sim, "SCALAR_MAX", 0)


@pytest.mark.parametrize("seed", range(4))
def test_scalar_ir_quick_test_decides_as_casting_every_ray(seed):
    """ScalarSensors.ir skips the rays that cannot trigger (no box or robot near, trigger length
    inside the walls); it must read what casting every ray reads (``boxes`` None), with and
    without jittered thresholds, on random poses and on poses exactly at a wall's threshold."""
    import pymunk

    from pega.world.geometry import WALL_R

    cfg = WorldConfig(obstacles=3)
    w = World(cfg, 6, np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 7)
    sc = w.scalar
    every_ray = sim.ScalarSensors(cfg, w.space, w.bodies, w.shapes, w.commands, w.alive, w.light)
    assert every_ray.boxes is None and sc.boxes is not None
    casts = []
    real = pymunk.Space.segment_query_first
    skipped = 0
    r, thr = cfg.robot_radius, cfg.ir_threshold
    rel = math.radians(cfg.ir_angle_deg + cfg.ir_cone_deg)
    for trial in range(300):
        for i in range(6):
            place(w, i, *rng.uniform(0.0, cfg.arena_w, 2), float(rng.uniform(-10, 10)))
        if trial % 3 == 0:  # robot 0 with a ray's trigger point exactly on the left wall's surface
            place(w, 0, WALL_R + r + thr, float(rng.uniform(0.5, 2.5)), math.pi - rel)
        jitter = trial % 2 == 1
        thrs = np.clip(thr + 0.03 * rng.standard_normal((6, 2)), 0.0, cfg.ir_range) if jitter else None
        sc.ir_thr = every_ray.ir_thr = thrs
        for i in range(6):
            casts.clear()
            pymunk.Space.segment_query_first = lambda self, *a: (casts.append(1), real(self, *a))[1]
            try:
                quick = sc.ir(i)
                n_quick = len(casts)
                full = every_ray.ir(i)
            finally:
                pymunk.Space.segment_query_first = real
            assert quick == full, (trial, i, w.pose(i), quick, full)
            skipped += len(casts) - 2 * n_quick
    assert skipped > 0, "the quick test never skipped a ray"
