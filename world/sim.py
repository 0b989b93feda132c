"""The world: a pymunk arena with differential-drive robots, their sensors and the IR channel.

``World.senses()`` gives every live robot's Sense for the current loop; ``World.step(commands)``
applies one Command per robot for one loop (tick_s, in ``substeps`` physics steps) and advances
the IR channel. Deterministic for a given config, colony size and generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk

from pega_core.interface import Action, Command, Phase, Quadrant, Sense

from .arena import Layout, draw_layout
from .config import WorldConfig
from .ir_link import Channel

ROBOT, STATIC = 1, 2
LAMP_CATEGORY = 0b100
SEEN_BY_IR = pymunk.ShapeFilter.ALL_MASKS() ^ LAMP_CATEGORY


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass(slots=True)
class WorldStats:
    """Physical counters for the run summary."""

    collisions: int = 0
    deaths: int = 0


class World:
    """A colony's arena. Robot ids are 0..n_robots-1."""

    def __init__(self, cfg: WorldConfig, n_robots: int, rng: np.random.Generator):
        cfg.validate()
        self.cfg = cfg
        self.rng = rng
        self.tick = 0
        self.layout: Layout = draw_layout(cfg, n_robots, rng)
        self.light = self.layout.light
        self.space = pymunk.Space()
        self.space.collision_slop = 0.0005
        self.space.collision_bias = 1e-9  # resolve overlaps within a substep or two: motors push hard
        self.space.iterations = 10
        self._build_static()
        self.bodies: list[pymunk.Body] = []
        self.shapes: list[pymunk.Circle] = []
        for i, (x, y, th) in enumerate(self.layout.starts):
            body = pymunk.Body(1.0, float("inf"))
            body.position, body.angle = (x, y), th
            shape = pymunk.Circle(body, cfg.robot_radius)
            shape.friction, shape.elasticity = 1.0, 0.0
            shape.collision_type = ROBOT
            shape.filter = pymunk.ShapeFilter(group=i + 1)
            self.space.add(body, shape)
            self.bodies.append(body)
            self.shapes.append(shape)
        self.robot_ids = list(range(n_robots))
        self.alive: set[int] = set(self.robot_ids)
        self.commands: dict[int, Command] = {i: Command(Action.STOP) for i in self.robot_ids}
        self.channel = Channel(cfg.bit_error_rate, rng)
        self.stats = WorldStats()
        self._last_ir: dict[int, tuple[bool, bool]] = {}
        self.arena_info = {
            "w": cfg.arena_w, "h": cfg.arena_h, "robot_r": cfg.robot_radius, "lamp_r": cfg.lamp_radius,
            "ir_angle_deg": cfg.ir_angle_deg, "ir_reach": cfg.ir_threshold,
            "boxes": [[b.x, b.y, b.half] for b in self.layout.boxes],
        }
        self.space.on_collision(ROBOT, ROBOT, begin=_on_begin, data=self.stats)
        self.space.on_collision(ROBOT, STATIC, begin=_on_begin, data=self.stats)
        a, c = math.radians(cfg.ir_angle_deg), math.radians(cfg.ir_cone_deg)
        self._ir_rays = ((a - c, a, a + c), (-a + c, -a, -a - c))
        self._ir_filters = [pymunk.ShapeFilter(group=i + 1, mask=SEEN_BY_IR) for i in self.robot_ids]

    def _build_static(self) -> None:
        cfg, sb = self.cfg, self.space.static_body
        w, h = cfg.arena_w, cfg.arena_h
        walls = [((0, 0), (w, 0)), ((w, 0), (w, h)), ((w, h), (0, h)), ((0, h), (0, 0))]
        for a, b in walls:
            seg = pymunk.Segment(sb, a, b, 0.01)
            seg.collision_type = STATIC
            self.space.add(seg)
        lamp = pymunk.Circle(sb, cfg.lamp_radius, self.layout.light)
        lamp.collision_type = STATIC
        lamp.filter = pymunk.ShapeFilter(categories=LAMP_CATEGORY)
        lamp.friction = 1.0
        self.space.add(lamp)
        for box in self.layout.boxes:
            x, y, s = box.x, box.y, box.half
            poly = pymunk.Poly(sb, [(x - s, y - s), (x + s, y - s), (x + s, y + s), (x - s, y + s)])
            poly.collision_type = STATIC
            self.space.add(poly)

    # -- sensing -------------------------------------------------------------------------------
    def pose(self, i: int) -> tuple[float, float, float]:
        b = self.bodies[i]
        return float(b.position.x), float(b.position.y), float(_wrap(b.angle))

    def _bearing(self, i: int, x: float, y: float) -> float:
        """Angle of point (x, y) seen from robot i, relative to its heading (+ = left)."""
        b = self.bodies[i]
        return _wrap(math.atan2(y - b.position.y, x - b.position.x) - b.angle)

    def _ir(self, i: int) -> tuple[bool, bool]:
        cfg, b = self.cfg, self.bodies[i]
        reach = cfg.robot_radius + cfg.ir_range
        out = []
        for rays in self._ir_rays:
            seen = False
            for rel in rays:
                a = b.angle + rel
                end = (b.position.x + reach * math.cos(a), b.position.y + reach * math.sin(a))
                hit = self.space.segment_query_first(b.position, end, 0.0, self._ir_filters[i])
                if hit is not None and hit.alpha * reach - cfg.robot_radius < cfg.ir_threshold:
                    seen = True
                    break
            out.append(seen)
        return out[0], out[1]

    def _clear_line(self, i: int, j: int) -> bool:
        """Nothing but robots i and j lies on the segment between their centres."""
        hits = self.space.segment_query(self.bodies[i].position, self.bodies[j].position, 0.0,
                                        pymunk.ShapeFilter(mask=SEEN_BY_IR))
        return all(h.shape is self.shapes[i] or h.shape is self.shapes[j] for h in hits)

    def _dist(self, i: int, j: int) -> float:
        return float((self.bodies[i].position - self.bodies[j].position).length)

    def _beacons(self, i: int) -> tuple[bool, bool]:
        cfg = self.cfg
        centre, half = math.radians(cfg.beacon_centre_deg), math.radians(cfg.beacon_half_deg)
        left = right = False
        for j in self.alive:
            if j == i or not self.commands[j].beacon or self._dist(i, j) > cfg.beacon_range:
                continue
            pj = self.bodies[j].position
            rel = self._bearing(i, pj.x, pj.y)
            in_left, in_right = abs(rel - centre) <= half, abs(rel + centre) <= half
            if (in_left or in_right) and self._clear_line(i, j):
                left, right = left or in_left, right or in_right
        return left, right

    def linked(self, i: int, j: int) -> bool:
        """An IR link holds between i and j: range, mutual facing and line of sight."""
        cfg = self.cfg
        if self._dist(i, j) >= cfg.link_range:
            return False
        facing = math.radians(cfg.link_facing_deg)
        pi, pj = self.bodies[i].position, self.bodies[j].position
        if abs(self._bearing(i, pj.x, pj.y)) > facing or abs(self._bearing(j, pi.x, pi.y)) > facing:
            return False
        return self._clear_line(i, j)

    def _light_quadrant(self, i: int) -> int:
        rel = self._bearing(i, *self.light)
        q = math.pi / 4
        if -q <= rel < q:
            return Quadrant.FRONT
        if q <= rel < 3 * q:
            return Quadrant.LEFT
        if -3 * q <= rel < -q:
            return Quadrant.RIGHT
        return Quadrant.BACK

    def _bumper(self, i: int) -> bool:
        hit = []
        self.bodies[i].each_arbiter(lambda arb: hit.append(1))
        return bool(hit)

    def senses(self) -> dict[int, Sense]:
        """This loop's Sense for every live robot, keyed by id."""
        out = {}
        for i in sorted(self.alive):
            ir_l, ir_r = self._ir(i)
            self._last_ir[i] = (ir_l, ir_r)
            be_l, be_r = self._beacons(i)
            out[i] = Sense(self.tick, ir_l, ir_r, int(self._light_quadrant(i)), self._bumper(i),
                           be_l, be_r, self.channel.take(i), self.channel.busy(i))
        return out

    # -- acting --------------------------------------------------------------------------------
    def kill(self, i: int) -> None:
        """Robot i died: its body stays in the arena as a static obstacle."""
        if i not in self.alive:
            return
        self.alive.discard(i)
        self.stats.deaths += 1
        self.channel.cancel(i)
        self.commands[i] = Command(Action.STOP, phase=Phase.DONE)
        body = self.bodies[i]
        body.velocity, body.angular_velocity = (0, 0), 0
        body.body_type = pymunk.Body.STATIC
        self.space.reindex_shapes_for_body(body)

    def step(self, commands: dict[int, Command]) -> None:
        """Apply one command per live robot for one loop; missing commands mean STOP."""
        cfg = self.cfg
        for i in self.alive:
            self.commands[i] = commands.get(i, Command(Action.STOP, phase=self.commands[i].phase))
        for i in sorted(self.alive):
            cmd = self.commands[i]
            if cmd.tx:
                if len(cmd.tx) > cfg.max_frame_bytes:
                    self.channel.stats.tx_refused += 1
                else:
                    self.channel.start(i, cmd.tx, self.tick + cfg.frame_ticks(len(cmd.tx)) - 1)
        dt = cfg.tick_s / cfg.substeps
        for _ in range(cfg.substeps):
            for i in self.alive:
                body, action = self.bodies[i], self.commands[i].action
                if action == Action.FORWARD:
                    body.velocity = (cfg.speed * math.cos(body.angle), cfg.speed * math.sin(body.angle))
                    body.angular_velocity = 0.0
                else:
                    body.velocity = (0.0, 0.0)
                    body.angular_velocity = {Action.LEFT: cfg.turn_rate,
                                             Action.RIGHT: -cfg.turn_rate}.get(action, 0.0)
            self.space.step(dt)
        linked = {}
        for src in self.channel.active:
            linked[src] = {j for j in self.alive if j != src and self.linked(src, j)}
        self.channel.advance(self.tick, linked)
        self.tick += 1

    def snapshot(self) -> dict:
        """The arena and every robot's pose, phase, liveness, IR triggers and beacon, for viewers.

        robots: [id, x, y, heading, phase, alive, ir_left, ir_right, beacon];
        links: [src, dst] for every IR frame in flight that still reaches dst.
        """
        return {
            "tick": self.tick,
            "robots": [
                [i, *[round(v, 4) for v in self.pose(i)], int(self.commands[i].phase), i in self.alive,
                 *self._last_ir.get(i, (False, False)), bool(self.commands[i].beacon)]
                for i in self.robot_ids
            ],
            "light": list(self.light),
            "links": sorted([s, j] for s, tx in self.channel.active.items() for j in (tx.reach or ())),
            "arena": self.arena_info,
        }


def _on_begin(arbiter: pymunk.Arbiter, space: pymunk.Space, stats: WorldStats) -> None:
    stats.collisions += 1
