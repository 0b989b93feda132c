"""The world: a pymunk arena with differential-drive robots, their sensors and the IR channel.

``World.senses()`` gives every live robot's Sense for the current loop; ``World.step(commands)``
applies one Command per robot for one loop (tick_s, in ``substeps`` physics steps) and advances
the IR channel. Deterministic for a given config, colony size and generator.

Fast path (scales about linearly with the colony size). Each sensor has two implementations:

- the *scalar* one (``_ir``, ``_beacons``, ``_bumper``, ``_light_quadrant``, ``linked``): the
  definition, one robot or pair at a time, with exact pymunk queries; ``senses()`` and ``step()``
  use it for small colonies (at most ``scalar_max`` live robots, SCALAR_MAX = 12 by default),
  where it is faster than numpy's fixed costs;
- the *vectorised* one used above that: poses are read in one call (``pymunk.batch``), candidate
  pairs come from a k-d tree of the robot centres and of the box centres (scipy cKDTree), and
  bearings, cones, ranges, ray casts (ray vs circle, ray vs axis-aligned box or wall) and
  line-of-sight tests are numpy array operations. Per loop it costs O(N) plus the pairs within
  the longest range (about 7 per robot at 2 robots per m²).

Every vectorised decision is a comparison of a computed quantity with a threshold (a distance
with a range, a bearing with a cone edge, a ray's hit distance with the IR threshold...). numpy
may round differently from pymunk / ``math`` (SIMD atan2, hypot...), by ~1e-15; so a decision is
taken from the vectorised value only when it is further than ``EPS`` (1e-9 m or rad) from its
threshold, and otherwise recomputed by the scalar definition. The vectorised path therefore takes
exactly the scalar path's decisions (a disagreement would need a numpy error above 1e-9), and
the records are bit-identical to a world that ran the scalar code only.

Motors: the velocities of one loop are the same in all its substeps (turns are on the spot and
the bodies have infinite moment, so a FORWARD body's angle cannot change within the loop); they
are computed once per loop with ``math.cos``/``math.sin`` as the scalar code did, and written to
pymunk before each substep with ``pymunk.batch.set_space_bodies``.

Bumper: a robot's arbiters (``Body.each_arbiter``) are the contacts of the last substep, i.e. of
the poses at the end of the last ``step()``. While the bodies still stand where that step left
them, a contact is a geometric fact of those poses (centre distances against the radii), taken
from the arrays with the same ``EPS`` rule (``each_arbiter`` for the undecided few); once a body
was moved by hand (tests place bodies directly), before the first step and after a ``revive``
(a body that was static has no arbiters with static shapes), ``each_arbiter`` answers for every
robot, as in the scalar code.

Assumption of both paths: bodies are only moved by the physics or, by hand, followed by
``space.reindex_shapes_for_body`` (pymunk's queries read the shapes' cached positions).
"""

from __future__ import annotations

import math
import pickle
from dataclasses import dataclass

import numpy as np
import pymunk
import pymunk.batch as pmb
from scipy.spatial import cKDTree

from pega_core.interface import Action, Command, Phase, Quadrant, Sense

from .arena import Layout, draw_layout
from .config import WorldConfig
from .faults import apply as apply_faults
from .faults import faults_by_robot
from .ir_link import Channel

ROBOT, STATIC = 1, 2
LAMP_CATEGORY = 0b100
SEEN_BY_IR = pymunk.ShapeFilter.ALL_MASKS() ^ LAMP_CATEGORY
WALL_R = 0.01  # wall segments' radius (m)
EPS = 1e-9  # decisions nearer than this to their threshold go to the scalar definition
SCALAR_MAX = 12  # up to this many live robots the scalar code is faster than numpy's fixed costs
_PAD = 1e-6  # candidate searches reach this much further than any threshold
_POSE = pmb.BodyFields.BODY_ID | pmb.BodyFields.ANGLE | pmb.BodyFields.POSITION
_MOTOR = pmb.BodyFields.VELOCITY | pmb.BodyFields.ANGULAR_VELOCITY


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _wrap_np(a: np.ndarray) -> np.ndarray:
    return np.remainder(a + math.pi, 2 * math.pi) - math.pi


def _ang_eps(a: np.ndarray) -> np.ndarray:
    """Margin for an angle computed from a (possibly large, unwrapped) heading a."""
    return EPS + 1e-13 * np.abs(a)


@dataclass(slots=True)
class WorldStats:
    """Physical counters for the run summary."""

    collisions: int = 0  # bumper onsets: a robot's bumper pressed in a loop after a loop it was free
    deaths: int = 0


@dataclass(slots=True)
class _Geometry:
    """Neighbour structure of one set of robot positions.

    Directed pairs (src, dst), src != dst, of robot centres within ``reach`` (both directions,
    sorted by src; ``indptr`` indexes each src's run), with dst - src offsets and distances; and
    the (robot, box) pairs whose centres lie within the boxes' reach.
    """

    P: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    d: np.ndarray
    indptr: np.ndarray
    box_src: np.ndarray
    box_id: np.ndarray
    box_d: np.ndarray
    box_indptr: np.ndarray


def _expand(indptr: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each row r of ``rows`` the positions indptr[r]..indptr[r+1]-1: (row number, position)."""
    starts, counts = indptr[rows], indptr[rows + 1] - indptr[rows]
    total = int(counts.sum())
    owner = np.repeat(np.arange(len(rows)), counts)
    if total == 0:
        return owner, np.zeros(0, dtype=np.int64)
    first = np.cumsum(counts) - counts
    pos = np.arange(total) - np.repeat(first, counts) + np.repeat(starts, counts)
    return owner, pos


def _segment_hits_rect(px, py, ux, uy, tmax, x0, x1, y0, y1) -> np.ndarray:
    """Does the segment p + t u, 0 <= t <= tmax, meet the closed rectangle [x0,x1] x [y0,y1]?"""
    with np.errstate(divide="ignore", invalid="ignore"):
        ax, bx = (x0 - px) / ux, (x1 - px) / ux
        ay, by = (y0 - py) / uy, (y1 - py) / uy
    inx = (px >= x0) & (px <= x1)
    iny = (py >= y0) & (py <= y1)
    big = np.inf
    lo_x = np.where(ux == 0, np.where(inx, -big, big), np.minimum(ax, bx))
    hi_x = np.where(ux == 0, np.where(inx, big, -big), np.maximum(ax, bx))
    lo_y = np.where(uy == 0, np.where(iny, -big, big), np.minimum(ay, by))
    hi_y = np.where(uy == 0, np.where(iny, big, -big), np.maximum(ay, by))
    enter = np.maximum(np.maximum(lo_x, lo_y), 0.0)
    leave = np.minimum(np.minimum(hi_x, hi_y), tmax)
    return (enter <= leave) & (x0 <= x1) & (y0 <= y1)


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
        self.channel = Channel(cfg.bit_error_rate, rng, cfg.frame_loss_rate)
        self._faults = faults_by_robot(cfg.sensor_faults)
        self.stats = WorldStats()
        self._last_ir: dict[int, tuple[bool, bool]] = {}
        self.arena_info = {
            "w": cfg.arena_w, "h": cfg.arena_h, "robot_r": cfg.robot_radius, "lamp_r": cfg.lamp_radius,
            "ir_angle_deg": cfg.ir_angle_deg, "ir_reach": cfg.ir_threshold,
            "boxes": [[b.x, b.y, b.half] for b in self.layout.boxes],
        }
        self._bumped: dict[int, bool] = {}
        a, c = math.radians(cfg.ir_angle_deg), math.radians(cfg.ir_cone_deg)
        self._ir_rays = ((a - c, a, a + c), (-a + c, -a, -a - c))
        self._ir_filters = [pymunk.ShapeFilter(group=i + 1, mask=SEEN_BY_IR) for i in self.robot_ids]
        self._init_fast_path()

    # -- checkpoints (RELIABILITY-NOTES recipe A) -----------------------------------------------
    _TRANSIENT = ("_pose_buf", "_motor_buf", "_motor", "_box_tree", "_geo", "_contact_P",
                  "_id_order", "_ids_sorted")

    def checkpoint(self) -> bytes:
        """The whole simulation (space, bodies, channel, generator, counters, tick) as one pickle.

        Contract (recipe A): ``World.restore(checkpoint())`` is not the same world as this one
        (pymunk rebuilds its broadphase and drops private solver state), so a run that checkpoints
        must itself continue from the restored copy; then every later restore of the same bytes
        continues exactly as the run did.
        """
        return pickle.dumps(self, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def restore(data: bytes) -> "World":
        """The world a ``checkpoint`` holds; ValueError if the bytes are not one."""
        try:
            world = pickle.loads(data)
        except Exception as exc:
            raise ValueError(f"unreadable world checkpoint: {exc}") from None
        if not isinstance(world, World):
            raise ValueError("not a world checkpoint")
        return world

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k not in self._TRANSIENT}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._init_buffers()

    def _build_static(self) -> None:
        cfg, sb = self.cfg, self.space.static_body
        w, h = cfg.arena_w, cfg.arena_h
        walls = [((0, 0), (w, 0)), ((w, 0), (w, h)), ((w, h), (0, h)), ((0, h), (0, 0))]
        for a, b in walls:
            seg = pymunk.Segment(sb, a, b, WALL_R)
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

    # -- scalar definitions of the sensors (exact pymunk queries) ------------------------------
    def pose(self, i: int) -> tuple[float, float, float]:
        b = self.bodies[i]
        return float(b.position.x), float(b.position.y), float(_wrap(b.angle))

    def _bearing(self, i: int, x: float, y: float) -> float:
        """Angle of point (x, y) seen from robot i, relative to its heading (+ = left)."""
        b = self.bodies[i]
        return _wrap(math.atan2(y - b.position.y, x - b.position.x) - b.angle)

    def _ir_side(self, i: int, side: int) -> bool:
        """One IR sensor (0 = left, 1 = right): any of its three rays meets something nearer
        than the threshold from the robot's surface (the lamp is not seen)."""
        cfg, b = self.cfg, self.bodies[i]
        reach = cfg.robot_radius + cfg.ir_range
        pos, angle = b.position, b.angle  # read once: each access crosses into pymunk
        for rel in self._ir_rays[side]:
            a = angle + rel
            end = (pos.x + reach * math.cos(a), pos.y + reach * math.sin(a))
            hit = self.space.segment_query_first(pos, end, 0.0, self._ir_filters[i])
            if hit is not None and hit.alpha * reach - cfg.robot_radius < cfg.ir_threshold:
                return True
        return False

    def _ir(self, i: int) -> tuple[bool, bool]:
        return self._ir_side(i, 0), self._ir_side(i, 1)

    def _clear_line(self, i: int, j: int) -> bool:
        """Nothing but robots i and j lies on the segment between their centres."""
        hits = self.space.segment_query(self.bodies[i].position, self.bodies[j].position, 0.0,
                                        pymunk.ShapeFilter(mask=SEEN_BY_IR))
        return all(h.shape is self.shapes[i] or h.shape is self.shapes[j] for h in hits)

    def _dist(self, i: int, j: int) -> float:
        return float((self.bodies[i].position - self.bodies[j].position).length)

    def _beacon_cones(self, i: int, j: int) -> tuple[bool, bool]:
        """Robot j's beacon (if on and in range) in robot i's left / right cone; no line of sight."""
        cfg = self.cfg
        if j == i or not self.commands[j].beacon or self._dist(i, j) > cfg.beacon_range:
            return False, False
        centre, half = math.radians(cfg.beacon_centre_deg), math.radians(cfg.beacon_half_deg)
        pj = self.bodies[j].position
        rel = self._bearing(i, pj.x, pj.y)
        return abs(rel - centre) <= half, abs(rel + centre) <= half

    def _beacons(self, i: int) -> tuple[bool, bool]:
        left = right = False
        for j in self.alive:
            in_left, in_right = self._beacon_cones(i, j)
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

    def _senses_scalar(self) -> dict[int, tuple]:
        """The reference: every live robot's (ir_l, ir_r, light, bumper, beacon_l, beacon_r) from
        the scalar definitions, one robot at a time (for tests; no side effects)."""
        return {i: (*self._ir(i), int(self._light_quadrant(i)), self._bumper(i), *self._beacons(i))
                for i in sorted(self.alive)}

    # -- vectorised path -----------------------------------------------------------------------
    def _init_fast_path(self) -> None:
        cfg = self.cfg
        n = len(self.bodies)
        lay = pmb.get_body_layout(_POSE)
        self._pose_stride = lay.float_stride
        self._pose_ang = lay[pmb.BodyFields.ANGLE][0]
        self._pose_pos = lay[pmb.BodyFields.POSITION][0]
        mlay = pmb.get_body_layout(_MOTOR)
        self._motor_stride = mlay.float_stride
        self._motor_vel = mlay[pmb.BodyFields.VELOCITY][0]
        self._motor_ang = mlay[pmb.BodyFields.ANGULAR_VELOCITY][0]
        r = cfg.robot_radius
        self._ir_len = r + cfg.ir_threshold  # a ray triggers when it meets something this near the centre
        self._rel = np.array(self._ir_rays[0] + self._ir_rays[1])
        boxes = np.array([[b.x, b.y, b.half] for b in self.layout.boxes], dtype=float).reshape(-1, 3)
        self._boxes = boxes
        box_r = float(boxes[:, 2].max()) * math.sqrt(2) if len(boxes) else 0.0
        far = max(cfg.beacon_range, cfg.link_range, self._ir_len)
        self._reach = max(far, self._ir_len + r, 2 * r) + r + _PAD
        self._box_reach = max(far, self._ir_len, r) + box_r + _PAD
        w, h, wr = cfg.arena_w, cfg.arena_h, WALL_R
        # walls as rectangles: inside the capsule (inner) and around it (outer); segments for distances
        self._wall_inner = np.array([[0, w, -wr, wr], [w - wr, w + wr, 0, h], [0, w, h - wr, h + wr],
                                     [-wr, wr, 0, h]], dtype=float)
        self._wall_outer = np.array([[-wr, w + wr, -wr, wr], [w - wr, w + wr, -wr, h + wr],
                                     [-wr, w + wr, h - wr, h + wr], [-wr, wr, -wr, h + wr]], dtype=float)
        self._wall_seg = np.array([[0, 0, w, 0], [w, 0, w, h], [w, h, 0, h], [0, h, 0, 0]], dtype=float)
        self.scalar_max = SCALAR_MAX  # tests set 0 (always vectorised) or a big number (never)
        self.fast_stats = {"ir_exact": 0, "beacon_exact": 0, "los_exact": 0, "link_exact": 0,
                           "light_exact": 0, "bumper_exact": 0}
        assert n == len(self.robot_ids)
        self._init_buffers()

    def _init_buffers(self) -> None:
        """What the fast path derives from the live objects (rebuilt after a restore: body ids are
        addresses, buffers and trees do not pickle, a restored space has no arbiters yet)."""
        ids = np.array([b.id for b in self.bodies], dtype=np.uintp)
        self._id_order = np.argsort(ids, kind="stable")
        self._ids_sorted = ids[self._id_order]
        self._pose_buf = pmb.Buffer()
        self._motor_buf = pmb.Buffer()
        self._motor = np.zeros(0)
        self._box_tree = cKDTree(self._boxes[:, :2]) if len(self._boxes) else None
        self._geo: _Geometry | None = None
        self._contact_P: np.ndarray | None = None  # positions the arbiters describe (end of last step)

    def _read_poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (N, 2) and raw angles (N,) of every robot body, by robot id, and the robot id
        of each record in pymunk's body order (-1 for other bodies)."""
        buf = self._pose_buf
        buf.clear()
        pmb.get_space_bodies(self.space, _POSE, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp)
        fl = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, self._pose_stride)
        n = len(self.bodies)
        k = np.minimum(np.searchsorted(self._ids_sorted, ids), max(n - 1, 0))
        is_robot = (self._ids_sorted[k] == ids) if n else np.zeros(len(ids), bool)
        order = np.where(is_robot, self._id_order[k] if n else -1, -1)
        P = np.empty((n, 2))
        A = np.empty(n)
        rows = order[is_robot]
        P[rows] = fl[is_robot, self._pose_pos:self._pose_pos + 2]
        A[rows] = fl[is_robot, self._pose_ang]
        return P, A, order

    def _geometry(self, P: np.ndarray) -> _Geometry:
        g = self._geo
        if g is not None and np.array_equal(g.P, P):
            return g
        n = len(P)
        if n >= 2:
            tree = cKDTree(P, balanced_tree=False, compact_nodes=False)
            pairs = tree.query_pairs(self._reach, output_type="ndarray")
        else:
            tree, pairs = None, np.zeros((0, 2), dtype=np.intp)
        src = np.concatenate([pairs[:, 0], pairs[:, 1]]).astype(np.intp)
        dst = np.concatenate([pairs[:, 1], pairs[:, 0]]).astype(np.intp)
        key = src.astype(np.uint16) if n <= 65536 else src  # radix sort for small ints
        order = np.argsort(key, kind="stable")
        src, dst = src[order], dst[order]
        dx, dy = P[dst, 0] - P[src, 0], P[dst, 1] - P[src, 1]
        indptr = np.searchsorted(src, np.arange(n + 1))
        if self._box_tree is not None and n:
            tree = tree if tree is not None else cKDTree(P)
            m = tree.sparse_distance_matrix(self._box_tree, self._box_reach, output_type="ndarray")
            o = np.argsort(m["i"].astype(np.uint16) if n <= 65536 else m["i"], kind="stable")
            box_src, box_id, box_d = m["i"][o].astype(np.intp), m["j"][o].astype(np.intp), m["v"][o]
        else:
            box_src = box_id = np.zeros(0, dtype=np.intp)
            box_d = np.zeros(0)
        box_indptr = np.searchsorted(box_src, np.arange(n + 1))
        g = _Geometry(P.copy(), src, dst, dx, dy, np.sqrt(dx * dx + dy * dy), indptr,
                      box_src, box_id, box_d, box_indptr)
        self._geo = g
        return g

    def _alive_mask(self) -> np.ndarray:
        m = np.zeros(len(self.bodies), dtype=bool)
        m[list(self.alive)] = True
        return m

    def _fast_ir(self, g: _Geometry, A: np.ndarray, alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Left and right IR of every robot (only live ones are meaningful)."""
        n, r, L = len(A), self.cfg.robot_radius, self._ir_len
        rel = self._rel
        hits_yes, hits_amb = [], []  # flat indices robot * 6 + ray
        # other robots (live or dead): ray vs circle
        m = (g.d < L + r + _PAD) & alive[g.src]
        if m.any():
            i = g.src[m]
            cx, cy = g.dx[m][:, None], g.dy[m][:, None]
            ang = A[i][:, None] + rel[None, :]
            ux, uy = np.cos(ang), np.sin(ang)
            proj = cx * ux + cy * uy
            t = np.clip(proj, 0.0, max(L - EPS, 0.0))
            d2 = (cx - t * ux) ** 2 + (cy - t * uy) ** 2
            y = d2 < max(r - EPS, 0.0) ** 2
            t = np.clip(proj, 0.0, L + EPS)
            d2 = (cx - t * ux) ** 2 + (cy - t * uy) ** 2
            a = (d2 <= (r + EPS) ** 2) & ~y
            flat = i[:, None] * 6 + np.arange(6)
            hits_yes.append(flat[y])
            hits_amb.append(flat[a])
        # boxes and walls: ray vs rectangle
        P = g.P
        cand_i, rects_in, rects_out = [], [], []
        if len(g.box_src):
            bm = (g.box_d <= L + self._boxes[g.box_id, 2] * math.sqrt(2) + _PAD) & alive[g.box_src]
            bi, bb = g.box_src[bm], self._boxes[g.box_id[bm]]
            rect = np.stack([bb[:, 0] - bb[:, 2], bb[:, 0] + bb[:, 2], bb[:, 1] - bb[:, 2], bb[:, 1] + bb[:, 2]], 1)
            cand_i.append(bi)
            rects_in.append(rect)
            rects_out.append(rect)
        near = L + WALL_R + _PAD
        w, h = self.cfg.arena_w, self.cfg.arena_h
        for k, close in enumerate((P[:, 1] < near, P[:, 0] > w - near, P[:, 1] > h - near, P[:, 0] < near)):
            wi = np.flatnonzero(close & alive)
            if len(wi):
                cand_i.append(wi)
                rects_in.append(np.repeat(self._wall_inner[k:k + 1], len(wi), 0))
                rects_out.append(np.repeat(self._wall_outer[k:k + 1], len(wi), 0))
        if cand_i:
            i = np.concatenate(cand_i)
            ri, ro = np.concatenate(rects_in), np.concatenate(rects_out)
            ang = A[i][:, None] + rel[None, :]
            ux, uy = np.cos(ang), np.sin(ang)
            px, py = P[i, 0][:, None], P[i, 1][:, None]
            y = _segment_hits_rect(px, py, ux, uy, max(L - EPS, 0.0), (ri[:, 0] + EPS)[:, None], (ri[:, 1] - EPS)[:, None],
                                   (ri[:, 2] + EPS)[:, None], (ri[:, 3] - EPS)[:, None])
            a = _segment_hits_rect(px, py, ux, uy, L + EPS, (ro[:, 0] - EPS)[:, None], (ro[:, 1] + EPS)[:, None],
                                   (ro[:, 2] - EPS)[:, None], (ro[:, 3] + EPS)[:, None]) & ~y
            flat = i[:, None] * 6 + np.arange(6)
            hits_yes.append(flat[y])
            hits_amb.append(flat[a])
        yes = np.zeros(n * 6, dtype=bool)
        amb = np.zeros(n * 6, dtype=bool)
        if hits_yes:
            yes[np.concatenate(hits_yes)] = True
            amb[np.concatenate(hits_amb)] = True
        yes, amb = yes.reshape(n, 6), amb.reshape(n, 6)
        out = []
        for side, cols in enumerate((slice(0, 3), slice(3, 6))):
            s_yes = yes[:, cols].any(1)
            s_amb = amb[:, cols].any(1) & ~s_yes & alive
            for i in np.flatnonzero(s_amb).tolist():
                self.fast_stats["ir_exact"] += 1
                s_yes[i] = self._ir_side(i, side)
            out.append(s_yes)
        return out[0], out[1]

    def _fast_clear(self, g: _Geometry, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Line of sight for each pair (a[k], b[k]) of robots within the longest range: nothing but
        the two robots on the segment between their centres (boxes, walls and other robots, live or
        dead, block; the lamp does not)."""
        npairs = len(a)
        if npairs == 0:
            return np.zeros(0, dtype=bool)
        r, P = self.cfg.robot_radius, g.P
        ax, ay = P[a, 0], P[a, 1]
        Dx, Dy = P[b, 0] - ax, P[b, 1] - ay
        len2 = Dx * Dx + Dy * Dy
        blocked = np.zeros(npairs, dtype=bool)
        amb = len2 == 0.0
        # other robots: distance from their centre to the segment
        own, pos = _expand(g.indptr, a)
        keep = g.dst[pos] != b[own]
        own, pos = own[keep], pos[keep]
        if len(own):
            wx, wy = g.dx[pos], g.dy[pos]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.clip((wx * Dx[own] + wy * Dy[own]) / len2[own], 0.0, 1.0)
            d2 = (wx - t * Dx[own]) ** 2 + (wy - t * Dy[own]) ** 2
            y = d2 < max(r - EPS, 0.0) ** 2
            u = (d2 <= (r + EPS) ** 2) & ~y
            blocked |= np.bincount(own[y], minlength=npairs) > 0
            amb |= np.bincount(own[u], minlength=npairs) > 0
        # boxes near a
        own, pos = _expand(g.box_indptr, a)
        if len(own):
            bb = self._boxes[g.box_id[pos]]
            x0, x1, y0, y1 = bb[:, 0] - bb[:, 2], bb[:, 0] + bb[:, 2], bb[:, 1] - bb[:, 2], bb[:, 1] + bb[:, 2]
            px, py, ux, uy = ax[own], ay[own], Dx[own], Dy[own]
            y = _segment_hits_rect(px, py, ux, uy, 1.0, x0 + EPS, x1 - EPS, y0 + EPS, y1 - EPS)
            u = _segment_hits_rect(px, py, ux, uy, 1.0, x0 - EPS, x1 + EPS, y0 - EPS, y1 + EPS) & ~y
            blocked |= np.bincount(own[y], minlength=npairs) > 0
            amb |= np.bincount(own[u], minlength=npairs) > 0
        # walls: only a centre within the walls' radius of the boundary could see one
        lo = WALL_R + EPS
        w, h = self.cfg.arena_w, self.cfg.arena_h
        for k in (a, b):
            x, y = P[k, 0], P[k, 1]
            amb |= (x < lo) | (x > w - lo) | (y < lo) | (y > h - lo)
        clear = ~blocked
        for k in np.flatnonzero(amb & ~blocked).tolist():
            self.fast_stats["los_exact"] += 1
            clear[k] = self._clear_line(int(a[k]), int(b[k]))
        return clear

    def _fast_beacons(self, g: _Geometry, A: np.ndarray, alive: np.ndarray,
                      ids: list[int]) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.cfg
        n = len(A)
        left, right = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        cmds = self.commands
        on = np.fromiter((bool(cmds[i].beacon) for i in ids), dtype=bool, count=len(ids))
        if not on.any():
            return left, right
        beacon = np.zeros(n, dtype=bool)
        beacon[np.asarray(ids)[on]] = True
        rng = cfg.beacon_range
        m = alive[g.src] & beacon[g.dst] & (g.d <= rng + _PAD)
        src, dst, d = g.src[m], g.dst[m], g.d[m]
        dx, dy = g.dx[m], g.dy[m]
        centre, half = math.radians(cfg.beacon_centre_deg), math.radians(cfg.beacon_half_deg)
        rel = _wrap_np(np.arctan2(dy, dx) - A[src])
        e = _ang_eps(A[src])
        dl, dr = np.abs(rel - centre), np.abs(rel + centre)
        in_l = (dl <= half) & (d <= rng)
        in_r = (dr <= half) & (d <= rng)
        amb = (np.abs(d - rng) <= EPS) | (np.abs(dl - half) <= e) | (np.abs(dr - half) <= e)
        amb |= np.abs(np.abs(rel) - math.pi) <= e
        for k in np.flatnonzero(amb).tolist():
            self.fast_stats["beacon_exact"] += 1
            in_l[k], in_r[k] = self._beacon_cones(int(src[k]), int(dst[k]))
        seen = np.flatnonzero(in_l | in_r)
        clear = self._fast_clear(g, src[seen], dst[seen])
        ok = seen[clear]
        left[src[ok[in_l[ok]]]] = True
        right[src[ok[in_r[ok]]]] = True
        return left, right

    def _fast_light(self, P: np.ndarray, A: np.ndarray, alive: np.ndarray) -> np.ndarray:
        lx, ly = self.light
        rel = _wrap_np(np.arctan2(ly - P[:, 1], lx - P[:, 0]) - A)
        q = math.pi / 4
        out = np.select([(-q <= rel) & (rel < q), (q <= rel) & (rel < 3 * q), (-3 * q <= rel) & (rel < -q)],
                        [int(Quadrant.FRONT), int(Quadrant.LEFT), int(Quadrant.RIGHT)], int(Quadrant.BACK))
        e = _ang_eps(A)
        amb = np.zeros(len(A), dtype=bool)
        for edge in (-3 * q, -q, q, 3 * q):
            amb |= np.abs(rel - edge) <= e
        for i in np.flatnonzero(amb & alive).tolist():
            self.fast_stats["light_exact"] += 1
            out[i] = int(self._light_quadrant(i))
        return out

    def _fast_bumper(self, g: _Geometry, alive: np.ndarray) -> np.ndarray:
        cfg, P = self.cfg, g.P
        n, r = len(P), cfg.robot_radius
        if self._contact_P is None or not np.array_equal(P, self._contact_P):
            out = np.zeros(n, dtype=bool)
            for i in np.flatnonzero(alive).tolist():
                self.fast_stats["bumper_exact"] += 1
                out[i] = self._bumper(i)
            return out
        gaps = []  # (robot, gap) candidates: gap < 0 is a contact
        m = alive[g.src] & (g.d < 2 * r + _PAD)
        gaps.append((g.src[m], g.d[m] - 2 * r))
        lx, ly = self.light
        gaps.append((np.arange(n), np.hypot(P[:, 0] - lx, P[:, 1] - ly) - (cfg.lamp_radius + r)))
        for x0, y0, x1, y1 in self._wall_seg:
            sx, sy = x1 - x0, y1 - y0
            t = np.clip(((P[:, 0] - x0) * sx + (P[:, 1] - y0) * sy) / (sx * sx + sy * sy), 0.0, 1.0)
            gaps.append((np.arange(n), np.hypot(P[:, 0] - x0 - t * sx, P[:, 1] - y0 - t * sy) - (WALL_R + r)))
        if len(g.box_src):
            bb = self._boxes[g.box_id]
            qx = np.maximum(np.abs(P[g.box_src, 0] - bb[:, 0]) - bb[:, 2], 0.0)
            qy = np.maximum(np.abs(P[g.box_src, 1] - bb[:, 1]) - bb[:, 2], 0.0)
            gaps.append((g.box_src, np.hypot(qx, qy) - r))
        i = np.concatenate([k for k, _ in gaps])
        gap = np.concatenate([v for _, v in gaps])
        yes = np.zeros(n, dtype=bool)
        amb = np.zeros(n, dtype=bool)
        yes[i[gap < -EPS]] = True
        amb[i[np.abs(gap) <= EPS]] = True
        out = yes & alive
        for k in np.flatnonzero(amb & ~yes & alive).tolist():
            self.fast_stats["bumper_exact"] += 1
            out[k] = self._bumper(k)
        return out

    def senses(self) -> dict[int, Sense]:
        """This loop's Sense for every live robot, keyed by id, as its (possibly faulty) sensors read it."""
        out = self._true_senses()
        for i, sense in out.items():
            if sense.bumper and not self._bumped.get(i, False):
                self.stats.collisions += 1
            self._bumped[i] = sense.bumper
        if self._faults:
            for i in sorted(out):
                if i in self._faults:
                    out[i] = apply_faults(out[i], self._faults[i], self.rng)
        return out

    def _true_senses(self) -> dict[int, Sense]:
        ids = sorted(self.alive)
        if len(ids) <= self.scalar_max:
            out = {}
            for i in ids:
                ir_l, ir_r = self._ir(i)
                self._last_ir[i] = (ir_l, ir_r)
                be_l, be_r = self._beacons(i)
                out[i] = Sense(self.tick, ir_l, ir_r, int(self._light_quadrant(i)), self._bumper(i),
                               be_l, be_r, self.channel.take(i), self.channel.busy(i))
            return out
        P, A, _ = self._read_poses()
        g = self._geometry(P)
        alive = self._alive_mask()
        ir_l, ir_r = self._fast_ir(g, A, alive)
        be_l, be_r = self._fast_beacons(g, A, alive, ids)
        light = self._fast_light(P, A, alive)
        bump = self._fast_bumper(g, alive)
        k = np.asarray(ids)
        cols = [c[k].tolist() for c in (ir_l, ir_r, light, bump, be_l, be_r)]
        self._last_ir.update(zip(ids, zip(cols[0], cols[1])))
        rx, busy, tick = self.channel.take_each(ids), self.channel.busy_each(ids), self.tick
        return {i: Sense(tick, a, b, c, d, e, f, x, y)
                for i, a, b, c, d, e, f, x, y in zip(ids, *cols, rx, busy)}

    def _fast_links(self, g: _Geometry, A: np.ndarray, sources: list[int]) -> dict[int, set[int]]:
        """For each transmitter, the live robots linked to it (World.linked, vectorised)."""
        cfg = self.cfg
        n = len(A)
        alive = self._alive_mask()
        is_src = np.zeros(n, dtype=bool)
        is_src[sources] = True
        rng, facing = cfg.link_range, math.radians(cfg.link_facing_deg)
        m = is_src[g.src] & alive[g.dst] & (g.d < rng + _PAD)
        src, dst, d, dx, dy = g.src[m], g.dst[m], g.d[m], g.dx[m], g.dy[m]
        b_s = np.abs(_wrap_np(np.arctan2(dy, dx) - A[src]))
        b_d = np.abs(_wrap_np(np.arctan2(-dy, -dx) - A[dst]))
        ok = (d < rng) & (b_s <= facing) & (b_d <= facing)
        amb = (np.abs(d - rng) <= EPS) | (np.abs(b_s - facing) <= _ang_eps(A[src])) | \
              (np.abs(b_d - facing) <= _ang_eps(A[dst]))
        out: dict[int, set[int]] = {s: set() for s in sources}
        for k in np.flatnonzero(amb).tolist():
            self.fast_stats["link_exact"] += 1
            s, j = int(src[k]), int(dst[k])
            if self.linked(s, j):
                out[s].add(j)
        cand = np.flatnonzero(ok & ~amb)
        clear = self._fast_clear(g, src[cand], dst[cand])
        for s, j in zip(src[cand[clear]].tolist(), dst[cand[clear]].tolist()):
            out[s].add(j)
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

    def revive(self, i: int) -> None:
        """Robot i is back (its process rejoined): its body drives again from where it stood,
        starting from STOP. The inverse of ``kill``; deaths are not uncounted."""
        if i in self.alive or not 0 <= i < len(self.bodies):
            return
        body = self.bodies[i]
        body.body_type = pymunk.Body.DYNAMIC
        body.mass, body.moment = 1.0, float("inf")  # as built (DYNAMIC took the shapes' zero mass)
        body.velocity, body.angular_velocity = (0, 0), 0
        self.space.reindex_shapes_for_body(body)
        self.commands[i] = Command(Action.STOP)
        self.alive.add(i)
        self._contact_P = None  # its arbiters are those of a static body (none with static shapes)

    def _set_motors(self, A: np.ndarray, order: np.ndarray) -> None:
        """The velocities of this loop into the motor buffer, one record per body in pymunk's order."""
        cfg = self.cfg
        n_rec = len(order)
        if len(self._motor) != n_rec * self._motor_stride:
            self._motor = np.zeros(n_rec * self._motor_stride)
            self._motor_buf.set_float_buf(self._motor)
        rec = self._motor.reshape(n_rec, self._motor_stride)
        rec[:] = 0.0
        row = np.empty(len(self.bodies), dtype=np.intp)
        robots = order >= 0
        row[order[robots]] = np.flatnonzero(robots)
        cmds = self.commands
        ids = np.fromiter(self.alive, dtype=np.intp, count=len(self.alive))
        act = np.fromiter((cmds[i].action for i in ids.tolist()), dtype=np.int64, count=len(ids))
        v, vo, wo = cfg.speed, self._motor_vel, self._motor_ang
        fwd = ids[act == Action.FORWARD]
        if len(fwd):
            angles = A[fwd].tolist()
            rows = row[fwd]
            rec[rows, vo] = [v * math.cos(a) for a in angles]
            rec[rows, vo + 1] = [v * math.sin(a) for a in angles]
        rec[row[ids[act == Action.LEFT]], wo] = cfg.turn_rate
        rec[row[ids[act == Action.RIGHT]], wo] = -cfg.turn_rate

    def step(self, commands: dict[int, Command]) -> None:
        """Apply one command per live robot for one loop; missing commands mean STOP."""
        cfg = self.cfg
        own = self.commands
        for i in self.alive:
            cmd = commands.get(i)
            own[i] = cmd if cmd is not None else Command(Action.STOP, phase=own[i].phase)
        for i in sorted(i for i in self.alive if own[i].tx):
            cmd = own[i]
            if cmd.tx:
                if len(cmd.tx) > cfg.max_frame_bytes:
                    self.channel.stats.tx_refused += 1
                else:
                    self.channel.start(i, cmd.tx, self.tick + cfg.frame_ticks(len(cmd.tx)) - 1)
        dt = cfg.tick_s / cfg.substeps
        if len(self.alive) <= self.scalar_max:
            self._contact_P = None  # (the vectorised bumper trusts only its own steps)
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
        else:
            _, A, order = self._read_poses()
            self._set_motors(A, order)
            for _ in range(cfg.substeps):
                pmb.set_space_bodies(self.space, _MOTOR, self._motor_buf)
                self.space.step(dt)
            P, A, _ = self._read_poses()
            self._contact_P = P
            linked = {}
            if self.channel.active:
                linked = self._fast_links(self._geometry(P), A, list(self.channel.active))
        self.channel.advance(self.tick, linked)
        self.tick += 1

    def snapshot(self) -> dict:
        """The arena and every robot's pose, phase, liveness, IR triggers and beacon, for viewers.

        robots: [id, x, y, heading, phase, alive, ir_left, ir_right, beacon];
        links: [src, dst] for every IR frame in flight that still reaches dst.
        """
        P, A, _ = self._read_poses()  # the bodies' own floats, as pose(i) reads them
        xs, ys, angles = P[:, 0].tolist(), P[:, 1].tolist(), A.tolist()
        cmds, alive, last = self.commands, self.alive, self._last_ir
        return {
            "tick": self.tick,
            "robots": [
                [i, round(xs[i], 4), round(ys[i], 4), round(_wrap(angles[i]), 4), int(cmds[i].phase),
                 i in alive, *last.get(i, (False, False)), bool(cmds[i].beacon)]
                for i in self.robot_ids
            ],
            "light": list(self.light),
            "links": sorted([s, j] for s, tx in self.channel.active.items() for j in (tx.reach or ())),
            "arena": self.arena_info,
        }

