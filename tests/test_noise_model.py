"""The physical robot's noise (world/noise.py): its statistics, its seeding, its cost in draws,
and that both sensor paths and checkpoints keep it bit-identical."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

from pega.core.interface import Action, Command
from pega.world import World, WorldConfig
from pega.world import noise
from pega.world.arena import config_for_density

OFF = dict(speed_noise=0.0, turn_noise=0.0, heading_drift=0.0, ir_range_jitter=0.0, ir_miss_rate=0.0,
           ir_false_rate=0.0)
OLD_IR = dict(ir_angle_deg=30.0, ir_cone_deg=10.0)  # the placement before the physical robot


def _within(est: float, want: float, se: float, k: float = 5.0) -> bool:
    """est is within k standard errors of want."""
    return abs(est - want) <= k * se


def digest(cfg: WorldConfig, n: int, scalar_max: int, ticks: int = 150, seed: int = 7) -> str:
    """A digest of every Sense and every pose of a run under a seeded random command script."""
    w = World(cfg, n, np.random.default_rng(seed))
    w.scalar_max = scalar_max
    pol = np.random.default_rng(seed + 1)
    h = hashlib.sha256()
    for _ in range(ticks):
        s = w.senses()
        for i in sorted(s):
            x = s[i]
            h.update(repr((i, x.ir_left, x.ir_right, x.light, x.bumper, x.beacon_left, x.beacon_right, x.rx,
                           x.tx_busy)).encode())
        cmds = {}
        for i in sorted(s):
            a = int(pol.choice(4, p=[0.55, 0.15, 0.15, 0.15]))
            tx = b"hi" if pol.random() < 0.1 else None
            cmds[i] = Command(a, beacon=bool(pol.random() < 0.3), tx=tx)
        w.step(cmds)
        for i in w.robot_ids:
            h.update(np.float64(w.pose(i)).tobytes())
    h.update(repr((w.stats.collisions, w.channel.stats.frames_sent, w.channel.stats.frames_delivered)).encode())
    return h.hexdigest()[:16]


# Recorded with the code before the noise model existed (commit 984c3c8), ir placement +-30 deg.
BEFORE = {4: "21ebb83ce24df7a7", 30: "98449ce61e77ec38"}


# --------------------------------------------------------------------------- no noise, no change
@pytest.mark.parametrize("n, scalar_max", [(4, 12), (4, 0), (30, 0), (30, 100)])
def test_zero_noise_gives_the_records_of_the_world_before_the_noise_model(n, scalar_max):
    assert digest(WorldConfig(**OFF, **OLD_IR), n, scalar_max) == BEFORE[n]


def test_zero_noise_makes_no_draws_and_noise_on_does():
    for cfg, drawn in ((WorldConfig(**OFF), False), (WorldConfig(), True)):
        w = World(cfg, 5, np.random.default_rng(3))
        state = w.rng.bit_generator.state
        for _ in range(20):
            w.step({i: Command(Action.FORWARD) for i in w.senses()})
        assert (w.rng.bit_generator.state != state) is drawn


def test_noise_is_on_by_default_and_changes_the_records():
    cfg = WorldConfig()
    assert noise.motor_noisy(cfg) and noise.sensor_noisy(cfg)
    assert digest(WorldConfig(**OLD_IR), 4, 12) != BEFORE[4]


# --------------------------------------------------------------------------- statistics
def test_motor_noise_has_the_configured_mean_and_sd():
    cfg = WorldConfig(speed_noise=0.1, turn_noise=0.2, heading_drift=0.3)
    n = 30000
    actions = np.array([Action.FORWARD, Action.LEFT, Action.RIGHT, Action.STOP] * (n // 4))
    v, w = noise.motors(cfg, np.random.default_rng(1), actions)
    fwd, left, right, stop = (actions == a for a in (Action.FORWARD, Action.LEFT, Action.RIGHT, Action.STOP))
    k = n // 4
    sd_v, sd_t = cfg.speed * 0.1, cfg.turn_rate * 0.2
    assert _within(v[fwd].mean(), cfg.speed, sd_v / math.sqrt(k))
    assert _within(v[fwd].std(), sd_v, sd_v / math.sqrt(2 * k))
    assert _within(w[left].mean(), cfg.turn_rate, sd_t / math.sqrt(k))
    assert _within(w[right].mean(), -cfg.turn_rate, sd_t / math.sqrt(k))
    assert _within(w[left].std(), sd_t, sd_t / math.sqrt(2 * k))
    assert _within(w[fwd].mean(), 0.0, 0.3 / math.sqrt(k))
    assert _within(w[fwd].std(), 0.3, 0.3 / math.sqrt(2 * k))
    assert not v[left | right | stop].any() and not w[stop].any()
    assert (v >= 0).all() and (w[left] >= 0).all() and (w[right] <= 0).all()


@pytest.mark.parametrize("n", [3, noise.SMALL + 5, 500])
def test_motor_lists_give_the_doubles_of_the_array_path(n):
    # World.step's scalar path drives from motor_lists at any colony size (dead robots count in n)
    cfg = WorldConfig(speed_noise=0.1, turn_noise=0.2, heading_drift=0.3)
    actions = np.random.default_rng(3).integers(0, 4, n)
    v, w = noise.motors(cfg, np.random.default_rng(4), actions)
    vl, wl = noise.motor_lists(cfg, np.random.default_rng(4), actions.tolist())
    assert v.tolist() == vl and w.tolist() == wl
    assert np.array_equal(np.signbit(v), np.signbit(np.array(vl)))


def test_ir_noise_has_the_configured_jitter_and_rates():
    cfg = WorldConfig(ir_range_jitter=0.02, ir_miss_rate=0.1, ir_false_rate=0.05)
    n = 40000
    u = noise.sensor_draws(cfg, np.random.default_rng(2), n)
    assert u.shape == (n, 4)
    thr = noise.ir_thresholds(cfg, u)
    assert thr.shape == (n, 2) and (thr >= 0).all() and (thr <= cfg.ir_range).all()
    assert _within(thr.mean(), cfg.ir_threshold, 0.02 / math.sqrt(2 * n))
    assert _within(thr.std(), 0.02, 0.02 / math.sqrt(4 * n))
    assert abs(np.corrcoef(thr[:, 0], thr[:, 1])[0, 1]) < 5 / math.sqrt(n)  # the two sensors independently
    ids = np.arange(n)
    true_l, true_r = ids % 2 == 0, np.zeros(n, bool)
    left, right = noise.ir_flips(cfg, u, ids, true_l, true_r)
    miss = (true_l & ~left).sum() / true_l.sum()
    false = right.mean()
    assert _within(miss, 0.1, math.sqrt(0.1 * 0.9 / true_l.sum()))
    assert _within(false, 0.05, math.sqrt(0.05 * 0.95 / n))
    assert _within(left[~true_l].mean(), 0.05, math.sqrt(0.05 * 0.95 / (~true_l).sum()))


def test_a_world_drives_with_the_configured_speed_and_drift():
    """Robots far apart drive forward: their distances and heading changes over k loops spread as
    the per-loop model says (speed sd * dt * sqrt(k), drift sd * dt * sqrt(k))."""
    n, k = 100, 10
    cfg = config_for_density(WorldConfig(obstacles=0, speed_noise=0.1, heading_drift=0.5, **{
        key: 0.0 for key in ("turn_noise", "ir_range_jitter", "ir_miss_rate", "ir_false_rate")}), n, 0.2)
    w = World(cfg, n, np.random.default_rng(5))
    start = [w.bodies[i].position for i in range(n)]
    a0 = np.array([w.bodies[i].angle for i in range(n)])
    for _ in range(k):
        w.senses()
        w.step({i: Command(Action.FORWARD) for i in range(n)})
    free = [i for i in range(n) if not w.scalar.bumper(i)]  # (a bumped robot did not drive freely)
    assert len(free) > 80
    dist = np.array([(w.bodies[i].position - start[i]).length for i in free])
    turn = np.array([w.bodies[i].angle for i in free]) - a0[free]
    dt = cfg.tick_s
    want_d, sd_d = cfg.speed * dt * k, cfg.speed * 0.1 * dt * math.sqrt(k)
    sd_a = 0.5 * dt * math.sqrt(k)
    m = len(free)
    assert _within(dist.mean(), want_d, sd_d / math.sqrt(m) + 1e-3)  # + chord vs arc of the drifted path
    assert 0.6 * sd_d < dist.std() < 1.4 * sd_d
    assert _within(turn.mean(), 0.0, sd_a / math.sqrt(m))
    assert 0.7 * sd_a < turn.std() < 1.3 * sd_a


# --------------------------------------------------------------------------- seeding and paths
def test_same_seed_same_records_with_noise_on_and_another_seed_differs():
    cfg = WorldConfig()
    assert digest(cfg, 6, 12, seed=3) == digest(cfg, 6, 12, seed=3)
    assert digest(cfg, 6, 12, seed=3) != digest(cfg, 6, 12, seed=4)


@pytest.mark.parametrize("n", [6, 30])
def test_scalar_and_vectorised_paths_are_bit_identical_with_noise_on(n):
    cfg = WorldConfig(ir_range_jitter=0.03, ir_miss_rate=0.05, ir_false_rate=0.05, heading_drift=0.5)
    assert digest(cfg, n, 0) == digest(cfg, n, 10**6)


def test_a_restored_noisy_world_continues_like_every_other_restore_and_keeps_its_thresholds():
    w = World(WorldConfig(ir_range_jitter=0.03), 20, np.random.default_rng(9))
    w.scalar_max = 0
    for _ in range(15):
        w.step({i: Command(Action.FORWARD if i % 3 else Action.LEFT) for i in w.senses()})
    w.senses()
    data = w.checkpoint()
    a, b = World.restore(data), World.restore(data)
    assert np.array_equal(a.scalar.ir_thr, w.scalar.ir_thr)
    for x in (a, b):
        for _ in range(15):
            x.step({i: Command(Action.FORWARD if i % 3 else Action.RIGHT) for i in x.senses()})
    assert a.snapshot() == b.snapshot()
    assert a.rng.bit_generator.state == b.rng.bit_generator.state


@pytest.mark.parametrize("kw", [dict(speed_noise=-0.1), dict(turn_noise=1.5), dict(heading_drift=-1.0),
                                dict(ir_range_jitter=-0.01), dict(ir_miss_rate=2.0), dict(ir_false_rate=-0.5)])
def test_bad_noise_values_are_refused_naming_the_field(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        WorldConfig(**kw).validate()
