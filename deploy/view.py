"""The arena view: a pure renderer of world state maps, and the windows around it.

* ``render(surface, state, fitness_by_robot, options, stats)`` draws one state map (the payload
  of ``pega/<colony>/world/state``, or one entry of ``states.msgpack``) onto a pygame surface:
  arena, walls, boxes, the lamp, every robot (fitness as fill colour, phase as ring, heading,
  IR rays lit when triggered, beacon halo, dead robots crossed out), IR links, and a side panel
  (run, time, per-robot generation / fitness / best, the colony's mean-fitness curve).
  It reads nothing but its arguments; its caches (viewport background, panel, text) never change
  a pixel, so the live view, the replay window and the GIF/PNG export draw identical frames.
* ``LiveModel`` is the live view's state: zenoh callbacks hand it raw payloads, the window's
  thread drains them before drawing. ``Recording`` is a recorded run (``states.msgpack`` +
  ``generations.jsonl``); its frame ``i`` is ``states[i]`` with the records whose
  ``t_sim <= states[i]["t_sim"]``.
* ``run_live`` / ``run_replay`` are the windows, ``export`` the headless GIF/PNG writer.

Library: pygame-ce (see docs/view.md).
"""

from __future__ import annotations

import bisect
import collections
import itertools
import math
import os
import threading
import time
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import pygame  # noqa: E402

PHASES = ("evaluating", "seeking", "exchanging", "done")

# -- colours ---------------------------------------------------------------------------------
BACKGROUND = (34, 36, 42)
FLOOR = (238, 234, 224)
GRID = (222, 217, 204)
WALL = (70, 72, 80)
BOX = (132, 120, 104)
BOX_EDGE = (92, 82, 70)
LAMP = (255, 214, 40)
LAMP_EDGE = (205, 140, 0)
GLOW = (255, 226, 90)
UNKNOWN_FITNESS = (150, 156, 170)
DEAD_FILL = (92, 92, 96)
DEAD_MARK = (200, 30, 30)
HEADING = (20, 20, 24)
RAY_OFF = (200, 194, 180)
RAY_ON = (240, 40, 40)
LINK = (255, 120, 0)
BEACON = (70, 150, 255)
FOLLOW = (0, 170, 255)
PHASE_RING = {0: ((30, 30, 34), 1), 1: (BEACON, 2), 2: ((220, 40, 210), 3), 3: ((160, 160, 160), 1)}
PANEL = (26, 28, 33)
PANEL_RULE = (60, 63, 72)
TEXT = (225, 228, 235)
TEXT_DIM = (140, 145, 158)
CURVE_MEAN = (240, 170, 60)
CURVE_BEST = (90, 200, 120)
OVERLAY = (15, 16, 20, 200)

_STOPS = ((0.0, (214, 62, 58)), (50.0, (240, 196, 60)), (100.0, (52, 176, 92)))


def _lerp_colour(f: float) -> tuple[int, int, int]:
    for (f0, c0), (f1, c1) in zip(_STOPS, _STOPS[1:]):
        if f <= f1:
            u = (f - f0) / (f1 - f0)
            return tuple(round(a + (b - a) * u) for a, b in zip(c0, c1))
    return _STOPS[-1][1]


FITNESS_COLOURS = tuple(_lerp_colour(float(i)) for i in range(101))


def fitness_colour(fitness: float | None) -> tuple[int, int, int]:
    """Fill colour of a robot whose last generation scored ``fitness`` (0 red … 100 green)."""
    if fitness is None or fitness != fitness:
        return UNKNOWN_FITNESS
    return FITNESS_COLOURS[min(100, max(0, int(round(fitness))))]


DEFAULT_ARENA = {"w": 3.0, "h": 3.0, "robot_r": 0.08, "lamp_r": 0.15, "ir_angle_deg": 30.0,
                 "ir_reach": 0.2, "boxes": []}


# -- per-run statistics from generation records ----------------------------------------------
def _record_dict(rec) -> dict:
    if isinstance(rec, dict):
        return rec
    from services.wire import record_to_dict

    return record_to_dict(rec)


_STAMPS = itertools.count(1)


class ColonyStats:
    """What the panel shows, from generation records (order of arrival does not matter).
    ``stamp`` is unique to this content (across instances too), so drawings can be cached on it."""

    def __init__(self):
        self.latest: dict[int, dict] = {}
        self.by_gen: dict[int, dict[int, tuple[float, float]]] = {}
        self._curve: list | None = None
        self.stamp = next(_STAMPS)

    def add(self, rec) -> None:
        r = _record_dict(rec)
        rid, gen = int(r["robot"]), int(r["generation"])
        row = {"generation": gen, "fitness": float(r["fitness"]),
               "best_fitness": float(r["best_fitness"]), "t_sim": float(r.get("t_sim") or 0.0)}
        old = self.latest.get(rid)
        if old is None or gen >= old["generation"]:
            self.latest[rid] = row
        self.by_gen.setdefault(gen, {})[rid] = (row["fitness"], row["best_fitness"])
        self._curve = None
        self.stamp = next(_STAMPS)

    def fitness_by_robot(self) -> dict[int, float]:
        return {rid: row["fitness"] for rid, row in self.latest.items()}

    def curve(self) -> list[tuple[int, float, float]]:
        """(generation, mean fitness, mean best) over the robots that finished that generation."""
        if self._curve is None:
            out = []
            for gen in sorted(self.by_gen):
                vals = list(self.by_gen[gen].values())
                out.append((gen, math.fsum(v[0] for v in vals) / len(vals),
                            math.fsum(v[1] for v in vals) / len(vals)))
            self._curve = out
        return self._curve


# -- options and geometry --------------------------------------------------------------------
@dataclass
class ViewOptions:
    """How to draw: zoom (1 = whole arena), followed robot, panel width (0: none), title."""

    zoom: float = 1.0
    follow: int | None = None
    panel_w: int = 300
    title: str = "pega"
    rays: bool = True
    labels: bool = True
    center: tuple[float, float] | None = None


@dataclass(frozen=True)
class Transform:
    """World metres (y up) to screen pixels (y down) inside the arena viewport."""

    scale: float
    ox: float  # screen x of world x = 0
    oy: float  # screen y of world y = 0

    def to_screen(self, x: float, y: float) -> tuple[int, int]:
        return round(self.ox + x * self.scale), round(self.oy - y * self.scale)

    def to_world(self, sx: float, sy: float) -> tuple[float, float]:
        return (sx - self.ox) / self.scale, (self.oy - sy) / self.scale


PAD = 12


def arena_of(state: dict | None) -> dict:
    arena = (state or {}).get("arena") or {}
    return {**DEFAULT_ARENA, **arena}


def viewport(surface_size: tuple[int, int], options: ViewOptions) -> pygame.Rect:
    w, h = surface_size
    panel = min(options.panel_w, max(0, w - 100))
    return pygame.Rect(0, 0, w - panel, h)


def _robot_pos(state: dict, rid: int) -> tuple[float, float] | None:
    for row in state.get("robots", ()):
        if row[0] == rid:
            return float(row[1]), float(row[2])
    return None


def transform(state: dict | None, options: ViewOptions, surface_size: tuple[int, int]) -> Transform:
    """The world-to-screen transform ``render`` uses for this state, options and surface size."""
    arena = arena_of(state)
    vp = viewport(surface_size, options)
    aw, ah = float(arena["w"]), float(arena["h"])
    fit = min((vp.w - 2 * PAD) / aw, (vp.h - 2 * PAD) / ah)
    scale = max(1e-3, fit * options.zoom)
    cx, cy = options.center or (aw / 2, ah / 2)
    if options.follow is not None and state:
        pos = _robot_pos(state, options.follow)
        if pos is not None:
            cx, cy = pos
    return Transform(scale, vp.x + vp.w / 2 - cx * scale, vp.y + vp.h / 2 + cy * scale)


# -- the renderer ----------------------------------------------------------------------------
class Renderer:
    """Draws state maps; keeps caches (static arena layers, text) that never change a pixel."""

    MAX_LAYER = 2400  # px per side of a cached static layer; bigger zooms draw directly
    TEXT_CACHE = 4096

    def __init__(self):
        self._fonts: dict[int, pygame.font.Font] = {}
        self._text: dict[tuple, pygame.Surface] = {}
        self._layers: dict[tuple, pygame.Surface] = {}
        self._glows: dict[int, pygame.Surface] = {}
        self._panel_cache: tuple | None = None

    # text ------------------------------------------------------------------------------
    def font(self, size: int) -> pygame.font.Font:
        if size not in self._fonts:
            if not pygame.font.get_init():
                pygame.font.init()
            self._fonts[size] = pygame.font.Font(None, size)
        return self._fonts[size]

    def text(self, s: str, size: int = 18, colour=TEXT) -> pygame.Surface:
        key = (s, size, colour)
        surf = self._text.get(key)
        if surf is None:
            if len(self._text) >= self.TEXT_CACHE:
                self._text.clear()
            surf = self._text[key] = self.font(size).render(s, True, colour)
        return surf

    def blit_text(self, target, s, pos, size=18, colour=TEXT, align="left") -> pygame.Rect:
        surf = self.text(s, size, colour)
        x, y = pos
        if align == "right":
            x -= surf.get_width()
        elif align == "center":
            x -= surf.get_width() // 2
        return target.blit(surf, (x, y))

    # static arena ------------------------------------------------------------------------
    @staticmethod
    def _arena_key(arena: dict) -> tuple:
        return (float(arena["w"]), float(arena["h"]), tuple(tuple(map(float, b)) for b in arena["boxes"]))

    def _draw_static(self, target: pygame.Surface, tf: Transform, arena: dict) -> None:
        aw, ah, s = float(arena["w"]), float(arena["h"]), tf.scale
        x0, y0 = tf.to_screen(0, ah)
        x1, y1 = tf.to_screen(aw, 0)
        pygame.draw.rect(target, FLOOR, (x0, y0, x1 - x0, y1 - y0))
        step = 0.5 if s * 0.5 >= 12 else 1.0
        if s * step >= 12:
            k = 1
            while k * step < aw - 1e-9:
                gx = tf.to_screen(k * step, 0)[0]
                pygame.draw.line(target, GRID, (gx, y0), (gx, y1 - 1))
                k += 1
            k = 1
            while k * step < ah - 1e-9:
                gy = tf.to_screen(0, k * step)[1]
                pygame.draw.line(target, GRID, (x0, gy), (x1 - 1, gy))
                k += 1
        for bx, by, half in arena["boxes"]:
            bx0, by0 = tf.to_screen(bx - half, by + half)
            bx1, by1 = tf.to_screen(bx + half, by - half)
            rect = (bx0, by0, bx1 - bx0, by1 - by0)
            pygame.draw.rect(target, BOX, rect)
            pygame.draw.rect(target, BOX_EDGE, rect, max(1, round(s * 0.01)))
        wall = max(2, round(s * 0.03))
        pygame.draw.rect(target, WALL, (x0 - wall, y0 - wall, x1 - x0 + 2 * wall, y1 - y0 + 2 * wall), wall)

    def _static(self, target: pygame.Surface, tf: Transform, arena: dict) -> None:
        aw, ah, s = float(arena["w"]), float(arena["h"]), tf.scale
        margin = max(2, round(s * 0.03)) + 2
        lw, lh = round(aw * s) + 2 * margin, round(ah * s) + 2 * margin
        if lw > self.MAX_LAYER or lh > self.MAX_LAYER:
            self._draw_static(target, tf, arena)
            return
        key = (self._arena_key(arena), round(s, 6))
        layer = self._layers.get(key)
        if layer is None:
            if len(self._layers) > 16:
                self._layers.clear()
            layer = pygame.Surface((lw, lh), 0, 32)
            layer.fill(BACKGROUND)
            self._draw_static(layer, Transform(s, margin, margin + ah * s), arena)
            self._layers[key] = layer
        x0, y0 = tf.to_screen(0, ah)
        target.blit(layer, (x0 - margin, y0 - margin))

    def _background(self, surface, tf: Transform, vp: pygame.Rect, arena: dict, light, options: ViewOptions) -> None:
        """The viewport's background, static arena and lamp: one cached blit while the view stands still."""
        if options.follow is not None:  # the arena moves every frame: compose it
            surface.fill(BACKGROUND, vp)
            self._static(surface, tf, arena)
            self._lamp(surface, tf, arena, light)
            return
        light = (float(light[0]), float(light[1])) if light else None
        key = ("viewport", self._arena_key(arena), light, round(tf.scale, 6), round(tf.ox, 3), round(tf.oy, 3),
               vp.x, vp.y, vp.w, vp.h)
        bg = self._layers.get(key)
        if bg is None:
            if len(self._layers) > 16:
                self._layers.clear()
            bg = pygame.Surface(vp.size, 0, 32)
            bg.fill(BACKGROUND)
            local = Transform(tf.scale, tf.ox - vp.x, tf.oy - vp.y)
            self._static(bg, local, arena)
            self._lamp(bg, local, arena, light)
            self._layers[key] = bg
        surface.blit(bg, vp.topleft)

    def _lamp(self, surface, tf: Transform, arena: dict, light) -> None:
        if not light:
            return
        s = tf.scale
        lx, ly = tf.to_screen(float(light[0]), float(light[1]))
        glow_r = max(4, round((float(arena["lamp_r"]) + 0.6) * s))
        if glow_r <= 1200:
            surface.blit(self._glow(glow_r), (lx - glow_r, ly - glow_r))
        lr = max(3, round(float(arena["lamp_r"]) * s))
        pygame.draw.circle(surface, LAMP, (lx, ly), lr)
        pygame.draw.circle(surface, LAMP_EDGE, (lx, ly), lr, max(1, lr // 6))

    def _glow(self, radius: int) -> pygame.Surface:
        g = self._glows.get(radius)
        if g is None:
            g = pygame.Surface((2 * radius + 1, 2 * radius + 1), pygame.SRCALPHA, 32)
            steps = 12
            for k in range(steps, 0, -1):
                a = round(100 * (1 - k / steps) ** 1.5) + 8
                pygame.draw.circle(g, (*GLOW, a), (radius, radius), max(1, round(radius * k / steps)))
            self._glows[radius] = g
        return g

    # one frame --------------------------------------------------------------------------
    def render(self, surface: pygame.Surface, state: dict | None, fitness_by_robot=None,
               options: ViewOptions | None = None, stats: ColonyStats | None = None) -> Transform:
        """Draw ``state`` (None: an empty arena) onto ``surface``; returns the transform used."""
        options = options or ViewOptions()
        fitness_by_robot = fitness_by_robot or {}
        size = surface.get_size()
        vp = viewport(size, options)
        tf = transform(state, options, size)
        arena = arena_of(state)
        surface.set_clip(vp)
        try:
            self._background(surface, tf, vp, arena, (state or {}).get("light"), options)
            if state:
                self._dynamic(surface, tf, vp, state, arena, fitness_by_robot, options)
        finally:
            surface.set_clip(None)
        if vp.w < size[0]:
            self._panel(surface, pygame.Rect(vp.right, 0, size[0] - vp.right, size[1]), state,
                        fitness_by_robot, options, stats)
        return tf

    def _dynamic(self, surface, tf, vp, state, arena, fitness_by_robot, options) -> None:
        s = tf.scale
        robots = state.get("robots", ())
        dead = set(state.get("dead", ()))
        rr = float(arena["robot_r"])
        r_px = max(3, round(rr * s))
        reach = float(arena["ir_reach"])
        ir_a = math.radians(float(arena["ir_angle_deg"]))
        pos = {}
        for row in robots:
            pos[row[0]] = (float(row[1]), float(row[2]))
        link_w = max(2, r_px // 4)
        for link in state.get("links", ()):
            a, b = pos.get(link[0]), pos.get(link[1])
            if a is None or b is None:
                continue
            pa, pb = tf.to_screen(*a), tf.to_screen(*b)
            pygame.draw.line(surface, LINK, pa, pb, link_w)
            pygame.draw.circle(surface, LINK, pb, max(2, r_px // 3) + r_px)
        left, top, right, bottom = vp.left, vp.top, vp.right, vp.bottom
        cull = r_px * 2 + round((rr + reach) * s)
        draw_circle, draw_line = pygame.draw.circle, pygame.draw.line
        ray_w = 2 if r_px >= 6 else 1
        head_w = 2 if r_px >= 5 else 1
        labels = options.labels and r_px >= 8
        rays = options.rays
        for row in robots:
            rid, x, y, hd = row[0], float(row[1]), float(row[2]), float(row[3])
            phase = row[4] if len(row) > 4 else 0
            alive = (row[5] if len(row) > 5 else True) and rid not in dead
            ir_l, ir_r, beacon = (bool(row[6]), bool(row[7]), bool(row[8])) if len(row) > 8 else (False, False, False)
            sx, sy = round(tf.ox + x * s), round(tf.oy - y * s)
            if sx < left - cull or sx > right + cull or sy < top - cull or sy > bottom + cull:
                continue
            if rays and alive:
                for side, hit in ((ir_a, ir_l), (-ir_a, ir_r)):
                    a = hd + side
                    c, sn = math.cos(a), math.sin(a)
                    p0 = (round(sx + c * rr * s), round(sy - sn * rr * s))
                    p1 = (round(sx + c * (rr + reach) * s), round(sy - sn * (rr + reach) * s))
                    draw_line(surface, RAY_ON if hit else RAY_OFF, p0, p1, ray_w + (1 if hit else 0))
            if beacon and alive:
                draw_circle(surface, BEACON, (sx, sy), round(r_px * 1.7), 1)
            if alive:
                draw_circle(surface, fitness_colour(fitness_by_robot.get(rid)), (sx, sy), r_px)
                ring, width = PHASE_RING.get(phase, PHASE_RING[0])
                draw_circle(surface, ring, (sx, sy), r_px, min(width, max(1, r_px // 2)))
                hx, hy = round(sx + math.cos(hd) * r_px), round(sy - math.sin(hd) * r_px)
                draw_line(surface, HEADING, (sx, sy), (hx, hy), head_w)
            else:
                draw_circle(surface, DEAD_FILL, (sx, sy), r_px)
                d = max(2, round(r_px * 0.7))
                draw_line(surface, DEAD_MARK, (sx - d, sy - d), (sx + d, sy + d), 2)
                draw_line(surface, DEAD_MARK, (sx - d, sy + d), (sx + d, sy - d), 2)
            if rid == options.follow:
                draw_circle(surface, FOLLOW, (sx, sy), r_px + 4, 2)
            if labels:
                self.blit_text(surface, str(rid), (sx + r_px + 1, sy - r_px - 8), 16, HEADING)

    # side panel ---------------------------------------------------------------------------
    PANEL_HEADER = 93  # px: title and three lines of run figures; the rest is cached

    def _panel(self, surface, rect: pygame.Rect, state, fitness_by_robot, options, stats) -> None:
        head = pygame.Rect(rect.x, rect.y, rect.w, min(rect.h, self.PANEL_HEADER))
        pygame.draw.rect(surface, PANEL, head)
        pygame.draw.line(surface, PANEL_RULE, head.topleft, head.bottomleft)
        x, y = rect.x + 12, rect.y + 10
        self.blit_text(surface, options.title, (x, y), 24)
        y += 26
        if state:
            robots = state.get("robots", ())
            dead = set(state.get("dead", ())) | {r[0] for r in robots if len(r) > 5 and not r[5]}
            done = len(state.get("done", ()))
            lines = (f"run {state.get('run', 0)}   t {float(state.get('t_sim', 0.0)):.1f} s   tick {state.get('tick', 0)}",
                     f"{float(state.get('tps', 0.0)):.0f} ticks/s   {len(state.get('links', ()))} IR links",
                     f"{len(robots)} robots   {len(robots) - len(dead)} alive   {len(dead)} dead   {done} done")
            for line in lines:
                self.blit_text(surface, line, (x, y), 18, TEXT_DIM)
                y += 17
        if rect.h <= head.h:
            return
        # below the header: curve, legend and table change only with records, phases, deaths
        rows_key = None
        if state:
            dead_ids = set(state.get("dead", ()))
            rows_key = tuple((r[0], r[4] if len(r) > 4 else 0, (r[5] if len(r) > 5 else True) and r[0] not in dead_ids)
                             for r in state.get("robots", ()))
        key = (stats.stamp if stats is not None else None, rows_key, options.follow, rect.w, rect.h)
        cached = self._panel_cache
        if cached is None or cached[0] != key:
            low = pygame.Surface((rect.w, rect.h - head.h), 0, 32)
            low.fill(PANEL)
            pygame.draw.line(low, PANEL_RULE, (0, 0), (0, low.get_height()))
            w, ly = rect.w - 24, 0
            ly = self._curve(low, pygame.Rect(12, ly, w, 110), stats) + 10
            ly = self._legend(low, 12, ly, w) + 4
            if state:
                self._table(low, pygame.Rect(12, ly, w, low.get_height() - ly - 6), state, stats, options)
            cached = self._panel_cache = (key, low)
        surface.blit(cached[1], (rect.x, rect.y + head.h))

    def _curve(self, surface, box: pygame.Rect, stats) -> int:
        self.blit_text(surface, "mean fitness", (box.x, box.y), 16, CURVE_MEAN)
        self.blit_text(surface, "mean best", (box.x + 90, box.y), 16, CURVE_BEST)
        plot = pygame.Rect(box.x + 22, box.y + 16, box.w - 24, box.h - 30)
        pygame.draw.rect(surface, PANEL_RULE, plot, 1)
        self.blit_text(surface, "100", (plot.x - 3, plot.y - 4), 14, TEXT_DIM, "right")
        self.blit_text(surface, "0", (plot.x - 3, plot.bottom - 8), 14, TEXT_DIM, "right")
        curve = stats.curve() if stats else []
        last_gen = curve[-1][0] if curve else 0
        self.blit_text(surface, "generation", (plot.centerx, plot.bottom + 2), 14, TEXT_DIM, "center")
        self.blit_text(surface, str(last_gen), (plot.right, plot.bottom + 2), 14, TEXT_DIM, "right")
        if curve:
            span = max(1, last_gen)

            def pt(g, f):
                return (round(plot.x + 1 + (plot.w - 3) * g / span),
                        round(plot.bottom - 2 - (plot.h - 4) * min(100.0, max(0.0, f)) / 100.0))

            for idx, colour in ((2, CURVE_BEST), (1, CURVE_MEAN)):
                pts = [pt(c[0], c[idx]) for c in curve]
                if len(pts) == 1:
                    pygame.draw.circle(surface, colour, pts[0], 2)
                else:
                    pygame.draw.lines(surface, colour, False, pts, 2)
            m = curve[-1]
            self.blit_text(surface, f"{m[1]:.1f}", (plot.right - 4, plot.y + 3), 14, CURVE_MEAN, "right")
            self.blit_text(surface, f"{m[2]:.1f}", (plot.right - 40, plot.y + 3), 14, CURVE_BEST, "right")
        return box.bottom

    def _legend(self, surface, x, y, w) -> int:
        key = ("legend", w)
        layer = self._layers.get(key)
        if layer is None:
            layer = self._layers[key] = pygame.Surface((w, 30), 0, 32)
            layer.fill(PANEL)
            self._draw_legend(layer, 0, 0, w)
        surface.blit(layer, (x, y))
        return y + 30

    def _draw_legend(self, surface, x, y, w) -> None:
        cx = x
        for phase, name in enumerate(PHASES):
            ring, width = PHASE_RING[phase]
            pygame.draw.circle(surface, UNKNOWN_FITNESS, (cx + 6, y + 6), 6)
            pygame.draw.circle(surface, ring if phase != 0 else (230, 230, 230), (cx + 6, y + 6), 6, min(width, 3))
            r = self.blit_text(surface, name, (cx + 15, y), 15, TEXT_DIM)
            cx = r.right + 9
        y += 16
        cx = x
        pygame.draw.circle(surface, DEAD_FILL, (cx + 6, y + 6), 6)
        pygame.draw.line(surface, DEAD_MARK, (cx + 2, y + 2), (cx + 10, y + 10), 2)
        pygame.draw.line(surface, DEAD_MARK, (cx + 2, y + 10), (cx + 10, y + 2), 2)
        r = self.blit_text(surface, "dead", (cx + 15, y), 15, TEXT_DIM)
        cx = r.right + 12
        bar_w = max(20, min(100, x + w - cx - 70))
        for i in range(bar_w):
            pygame.draw.line(surface, fitness_colour(100.0 * i / max(1, bar_w - 1)), (cx + i, y + 2), (cx + i, y + 10))
        self.blit_text(surface, "fitness 0-100", (cx + bar_w + 5, y), 15, TEXT_DIM)

    def _table(self, surface, box: pygame.Rect, state, stats, options) -> None:
        cols = (("id", 30), ("gen", 80), ("fitness", 150), ("best", 210))
        for name, cx in cols:
            self.blit_text(surface, name, (box.x + cx, box.y), 16, TEXT_DIM, "right")
        pygame.draw.line(surface, PANEL_RULE, (box.x, box.y + 15), (box.right, box.y + 15))
        row_h = 16
        rows = state.get("robots", ())
        fit_rows = max(0, (box.h - 18) // row_h)
        dead = set(state.get("dead", ()))
        latest = stats.latest if stats else {}
        start = 0
        if len(rows) > fit_rows and options.follow is not None:
            idx = next((i for i, r in enumerate(rows) if r[0] == options.follow), 0)
            start = max(0, min(len(rows) - fit_rows + 1, idx - fit_rows // 2))
        shown = rows[start:start + fit_rows] if len(rows) <= fit_rows else rows[start:start + fit_rows - 1]
        y = box.y + 18
        for row in shown:
            rid = row[0]
            alive = (row[5] if len(row) > 5 else True) and rid not in dead
            rec = latest.get(rid)
            if rid == options.follow:
                pygame.draw.rect(surface, (40, 60, 80), (box.x, y - 1, box.w, row_h))
            colour = fitness_colour(rec["fitness"] if rec else None) if alive else DEAD_FILL
            pygame.draw.circle(surface, colour, (box.x + 6, y + 6), 5)
            ring, width = PHASE_RING.get(row[4] if len(row) > 4 else 0, PHASE_RING[0])
            if not alive:
                ring, width = DEAD_MARK, 2
            pygame.draw.circle(surface, ring if ring != PHASE_RING[0][0] else PANEL, (box.x + 6, y + 6), 6,
                               min(width, 2))
            c = TEXT if alive else TEXT_DIM
            self.blit_text(surface, str(rid), (box.x + cols[0][1], y), 16, c, "right")
            if rec:
                self.blit_text(surface, str(rec["generation"] + 1), (box.x + cols[1][1], y), 16, c, "right")
                self.blit_text(surface, f"{rec['fitness']:.1f}", (box.x + cols[2][1], y), 16, c, "right")
                self.blit_text(surface, f"{rec['best_fitness']:.1f}", (box.x + cols[3][1], y), 16, c, "right")
            else:
                self.blit_text(surface, "-", (box.x + cols[1][1], y), 16, TEXT_DIM, "right")
            y += row_h
        if len(rows) > len(shown):
            self.blit_text(surface, f"{start} above, {len(rows) - start - len(shown)} below (Tab: follow)",
                           (box.x, y), 15, TEXT_DIM)


_DEFAULT = Renderer()


def render(surface: pygame.Surface, state: dict | None, fitness_by_robot=None,
           options: ViewOptions | None = None, stats: ColonyStats | None = None) -> Transform:
    """Draw one state map onto ``surface`` (see Renderer.render); returns the world-to-screen transform."""
    return _DEFAULT.render(surface, state, fitness_by_robot, options, stats)


def draw_overlay(surface: pygame.Surface, lines: list[str], options: ViewOptions,
                 renderer: Renderer | None = None) -> None:
    """A message box in the middle of the arena viewport (window only, never in exports)."""
    renderer = renderer or _DEFAULT
    if not lines:
        return
    vp = viewport(surface.get_size(), options)
    surfs = [renderer.text(s, 26 if i == 0 else 18, TEXT if i == 0 else TEXT_DIM) for i, s in enumerate(lines)]
    bw = max(s.get_width() for s in surfs) + 32
    bh = sum(s.get_height() + 4 for s in surfs) + 24
    box = pygame.Surface((bw, bh), pygame.SRCALPHA, 32)
    box.fill(OVERLAY)
    bx, by = vp.centerx - bw // 2, vp.centery - bh // 2
    surface.blit(box, (bx, by))
    y = by + 12
    for s in surfs:
        surface.blit(s, (vp.centerx - s.get_width() // 2, y))
        y += s.get_height() + 4


def draw_hint(surface: pygame.Surface, text: str, options: ViewOptions, renderer: Renderer | None = None) -> None:
    renderer = renderer or _DEFAULT
    vp = viewport(surface.get_size(), options)
    surf = renderer.text(text, 16, TEXT)
    w, h = surf.get_width() + 10, surf.get_height() + 6
    box = renderer._layers.get(("hint", w, h))
    if box is None:
        box = renderer._layers[("hint", w, h)] = pygame.Surface((w, h), pygame.SRCALPHA, 32)
        box.fill(OVERLAY)
    surface.blit(box, (vp.x, vp.bottom - h))
    surface.blit(surf, (vp.x + 5, vp.bottom - h + 3))


# -- the live model -----------------------------------------------------------------------------
class LiveModel:
    """State of a live view. Zenoh callbacks call ``on_state_bytes`` / ``on_status_bytes`` /
    ``on_end_bytes`` (or ``on_state`` / ``on_record`` / ``on_end`` with decoded values) from their
    threads; ``pump()`` (the window's thread) applies them; ``render`` draws the latest."""

    def __init__(self):
        self._lock = threading.Lock()
        self._latest = None  # newest state: bytes (undecoded) or dict
        self._records: collections.deque = collections.deque()
        self._ends: collections.deque = collections.deque()
        self.state: dict | None = None
        self.stats: dict[int, ColonyStats] = {}
        self.ended: dict[int, str] = {}
        self.states_seen = 0
        self.last_state_wall: float | None = None

    # callbacks (any thread) -------------------------------------------------------------------
    def on_state(self, state: dict) -> None:
        with self._lock:
            self._latest = state

    def on_state_bytes(self, raw: bytes) -> None:
        with self._lock:
            self._latest = raw

    def on_record(self, rec) -> None:
        self._records.append(rec)

    def on_status_bytes(self, raw: bytes) -> None:
        self._records.append(raw)

    def on_end(self, end: dict) -> None:
        self._ends.append(end)

    def on_end_bytes(self, raw: bytes) -> None:
        self._ends.append(raw)

    # the window's thread ----------------------------------------------------------------------
    def pump(self) -> bool:
        """Apply what arrived since the last call; True if anything changed."""
        from services import wire

        changed = False
        while self._records:
            rec = self._records.popleft()
            try:
                if isinstance(rec, (bytes, bytearray)):
                    rec = wire.record_to_dict(wire.decode_status(rec))
                rec = _record_dict(rec)
                self.stats.setdefault(int(rec.get("run", 0)), ColonyStats()).add(rec)
                changed = True
            except Exception:  # a malformed record is dropped, as the world would
                continue
        while self._ends:
            end = self._ends.popleft()
            try:
                if isinstance(end, (bytes, bytearray)):
                    end = wire.decode_end(end)
                self.ended[int(end["run"])] = str(end.get("reason", "done"))
                changed = True
            except Exception:
                continue
        with self._lock:
            latest, self._latest = self._latest, None
        if latest is not None:
            try:
                state = wire.decode_state(latest) if isinstance(latest, (bytes, bytearray)) else latest
            except wire.BadMessage:
                state = None
            if state is not None:
                self.state = state
                self.states_seen += 1
                self.last_state_wall = time.monotonic()
                changed = True
        return changed

    @property
    def run(self) -> int:
        return int((self.state or {}).get("run", 0))

    def current_stats(self) -> ColonyStats:
        return self.stats.setdefault(self.run, ColonyStats())

    def end_reason(self) -> str | None:
        return self.ended.get(self.run) if self.state is not None else None

    def render(self, surface: pygame.Surface, options: ViewOptions) -> Transform:
        self.pump()
        stats = self.current_stats()
        return render(surface, self.state, stats.fitness_by_robot(), options, stats)


# -- recordings ---------------------------------------------------------------------------------
class RecordingError(ValueError):
    """A directory without a usable recording; the message says what is missing."""


class Recording:
    """A recorded run: its state maps and its generation records."""

    def __init__(self, states: list[dict], records: list[dict], source: str = ""):
        if not states:
            raise RecordingError(f"{source or 'recording'} holds no states")
        self.states = states
        self.times = [float(s.get("t_sim", 0.0)) for s in states]
        self.records = sorted(records, key=lambda r: float(r.get("t_sim") or 0.0))
        self.record_times = [float(r.get("t_sim") or 0.0) for r in self.records]
        self.source = source
        self._stats = ColonyStats()
        self._applied = 0

    @classmethod
    def load(cls, directory: Path, run: int = 0) -> "Recording":
        from schemas.rundir import read_records
        from services.records import read_states, run_dir

        directory = Path(directory)
        if not directory.is_dir():
            raise RecordingError(f"{directory} is not a directory")
        candidates = [run_dir(directory, run), directory]
        for d in candidates:
            if (d / "states.msgpack").exists():
                break
        else:
            raise RecordingError(f"no recording of run {run} in {directory} "
                                 f"(expected {run_dir(directory, run) / 'states.msgpack'}; record with `pega run --record K`)")
        states = read_states(d / "states.msgpack")
        rec_path = d / "generations.jsonl"
        if rec_path.exists():
            records = read_records(rec_path)
        elif (directory / "generations.jsonl").exists():
            records = [r for r in read_records(directory / "generations.jsonl") if r.get("run", 0) == run]
        else:
            records = []
        states = [s for s in states if int(s.get("run", run)) == run] or states
        return cls(states, records, str(d))

    def __len__(self) -> int:
        return len(self.states)

    @property
    def t_start(self) -> float:
        return self.times[0]

    @property
    def t_end(self) -> float:
        return self.times[-1]

    def index_at(self, t: float) -> int:
        """The last frame with t_sim <= t (the first frame if t is before it)."""
        return max(0, bisect.bisect_right(self.times, t) - 1)

    def frames(self, t_from: float | None = None, t_to: float | None = None,
               step_s: float | None = None) -> list[int]:
        """Frame indices in [t_from, t_to]: every frame, or one per ``step_s`` simulated seconds."""
        lo = self.t_start if t_from is None else t_from
        hi = self.t_end if t_to is None else t_to
        if step_s is None:
            return [i for i, t in enumerate(self.times) if lo - 1e-9 <= t <= hi + 1e-9]
        out, k = [], 0
        while lo + k * step_s <= hi + 1e-9:
            out.append(self.index_at(lo + k * step_s))
            k += 1
        return out

    def stats_at(self, i: int) -> ColonyStats:
        """Panel statistics of frame i: the records with t_sim <= the frame's t_sim."""
        n = bisect.bisect_right(self.record_times, self.times[i] + 1e-9)
        if n < self._applied:
            self._stats, self._applied = ColonyStats(), 0
        for rec in self.records[self._applied:n]:
            self._stats.add(rec)
        self._applied = n
        return self._stats

    def render(self, surface: pygame.Surface, i: int, options: ViewOptions) -> Transform:
        stats = self.stats_at(i)
        return render(surface, self.states[i], stats.fitness_by_robot(), options, stats)


# -- windows ------------------------------------------------------------------------------------
def headless() -> None:
    """Render without a screen: SDL's dummy video driver (set before pygame.display is used)."""
    os.environ["SDL_VIDEODRIVER"] = "dummy"
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")


class WindowError(RuntimeError):
    """No window could be opened."""


def _open_window(size: tuple[int, int], caption: str) -> pygame.Surface:
    try:
        pygame.display.init()
        pygame.font.init()
        screen = pygame.display.set_mode(size, pygame.RESIZABLE)
    except pygame.error as exc:
        raise WindowError(f"cannot open a window ({exc}); without a screen use SDL_VIDEODRIVER=dummy "
                          "or `pega replay --gif`") from None
    pygame.display.set_caption(caption)
    pygame.key.set_repeat(300, 60)
    return screen


ZOOMS = (1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)


class Controls:
    """Keys common to the live and the replay window. ``handle`` returns True if the frame changed."""

    def __init__(self, options: ViewOptions):
        self.options = options
        self.paused = False
        self.quit = False
        self._digits = ""
        self._digits_t = 0.0

    def robot_ids(self, state: dict | None) -> list[int]:
        return [r[0] for r in (state or {}).get("robots", ())]

    def _follow(self, rid: int | None) -> None:
        o = self.options
        o.follow = rid
        if rid is not None and o.zoom < 2.0:
            o.zoom = 3.0
        if rid is None:
            o.zoom = 1.0

    def _zoom(self, up: bool) -> None:
        o = self.options
        k = min(range(len(ZOOMS)), key=lambda i: abs(ZOOMS[i] - o.zoom))
        o.zoom = ZOOMS[min(len(ZOOMS) - 1, k + 1)] if up else ZOOMS[max(0, k - 1)]

    def handle(self, event, state: dict | None) -> bool:
        o = self.options
        if event.type == pygame.QUIT:
            self.quit = True
            return False
        if event.type == pygame.MOUSEWHEEL:
            self._zoom(event.y > 0)
            return True
        if event.type in (pygame.VIDEORESIZE, pygame.WINDOWEXPOSED, pygame.WINDOWSIZECHANGED):
            return True
        if event.type != pygame.KEYDOWN:
            return False
        key, mods = event.key, event.mod
        if key in (pygame.K_q, pygame.K_ESCAPE):
            self.quit = True
        elif key in (pygame.K_SPACE, pygame.K_p):
            self.paused = not self.paused
        elif key in (pygame.K_PLUS, pygame.K_EQUALS, pygame.K_KP_PLUS):
            self._zoom(True)
        elif key in (pygame.K_MINUS, pygame.K_KP_MINUS):
            self._zoom(False)
        elif key == pygame.K_TAB:
            ids = self.robot_ids(state)
            if ids:
                back = bool(mods & pygame.KMOD_SHIFT)
                if o.follow not in ids:
                    self._follow(ids[-1] if back else ids[0])
                else:
                    self._follow(ids[(ids.index(o.follow) + (-1 if back else 1)) % len(ids)])
        elif event.unicode and event.unicode in "0123456789":
            digit = event.unicode
            now = time.monotonic()
            self._digits = (self._digits if now - self._digits_t < 0.8 else "") + digit
            self._digits_t = now
            ids = self.robot_ids(state)
            rid = int(self._digits)
            if rid not in ids and ids:
                self._digits, rid = digit, int(digit)
            if rid in ids:
                self._follow(rid)
        elif key in (pygame.K_a, pygame.K_BACKSPACE, pygame.K_BACKQUOTE):
            self._follow(None)
        else:
            return False
        return True


LIVE_HINT = "space pause   +/- zoom   0-9/Tab follow   a all   q quit"
REPLAY_HINT = "space pause   <-/-> step   [/] speed   Home restart   +/- zoom   0-9/Tab follow   q quit"


def _connect_loop(endpoint: str, colony: str, model: LiveModel, stop: threading.Event, holder: dict) -> None:
    """Open a client session (retrying while no router answers) and subscribe; never publishes."""
    import zenoh

    from services import bus, keys

    import sys

    while not stop.is_set():
        conf = bus.config("client", connect=endpoint)
        conf.insert_json5("connect/timeout_ms", "1000")
        try:
            session = zenoh.open(conf)
        except Exception as exc:  # no router yet: try again
            if "error" not in holder:
                print(f"pega view: no router at {endpoint} yet; retrying", file=sys.stderr, flush=True)
            holder["error"] = str(exc).split(" at ")[0]
            stop.wait(0.5)
            continue
        if stop.is_set():
            session.close()
            return
        holder["subs"] = [
            session.declare_subscriber(keys.state(colony), lambda s: model.on_state_bytes(s.payload.to_bytes())),
            session.declare_subscriber(keys.all_status(colony), lambda s: model.on_status_bytes(s.payload.to_bytes())),
            session.declare_subscriber(keys.end(colony), lambda s: model.on_end_bytes(s.payload.to_bytes())),
        ]
        holder["session"] = session
        holder.pop("error", None)
        return


def lower_priority() -> str:
    """Let this process (and the threads it starts afterwards) use only CPU the colony leaves:
    SCHED_IDLE on Linux, else nice 19. Returns what was applied."""
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
        return "SCHED_IDLE"
    except (AttributeError, OSError):
        pass
    try:
        os.nice(19)
        return "nice 19"
    except (AttributeError, OSError):
        return "normal"


def run_live(endpoint: str, colony: str, size=(1100, 700), fps: float = 30.0,
             seconds: float | None = None, exit_on_end: bool = False, snapshot: Path | None = None,
             report: bool = False, low_priority: bool = True) -> int:
    """`pega view`: a window on a running colony (subscribes only). Returns an exit code.

    Starts before the colony exists (retries the router, shows "waiting for colony state"), keeps
    the last frame when the colony ends ("ended"); ``exit_on_end`` closes it then instead, and
    ``snapshot`` saves the last frame shown as PNG on exit; ``report`` prints frames drawn,
    states received and the CPU time used, as one JSON line on exit. With ``low_priority`` (the
    default) the view runs under SCHED_IDLE, so it never takes a core from the colony's lockstep."""
    import signal

    priority = lower_priority() if low_priority else "normal"  # first: threads started later inherit it
    model = LiveModel()
    options = ViewOptions(title=f"colony {colony}")
    stop = threading.Event()
    holder: dict = {}
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    screen = _open_window(size, f"pega view - {colony} @ {endpoint}")
    connector = threading.Thread(target=_connect_loop, args=(endpoint, colony, model, stop, holder),
                                 name="pega-view-connect", daemon=True)
    connector.start()
    controls = Controls(options)
    clock = pygame.time.Clock()
    t_end = time.monotonic() + seconds if seconds else float("inf")
    dirty, overlay_key = True, None
    frames, t0, cpu0 = 0, time.monotonic(), time.process_time()
    try:
        while not stop.is_set() and not controls.quit and time.monotonic() < t_end:
            for event in pygame.event.get():
                dirty |= controls.handle(event, model.state)
                if event.type == pygame.VIDEORESIZE:
                    screen = pygame.display.get_surface()
            if not controls.paused:
                dirty |= model.pump()
            lines = _live_overlay(model, controls, endpoint, colony, holder)
            if lines != overlay_key:
                dirty, overlay_key = True, lines
            if dirty:
                stats = model.current_stats()
                render(screen, model.state, stats.fitness_by_robot(), options, stats)
                draw_overlay(screen, list(lines), options)
                draw_hint(screen, LIVE_HINT, options)
                pygame.display.flip()
                dirty = False
                frames += 1
            if exit_on_end and model.end_reason() is not None:
                break
            clock.tick(fps)
    except KeyboardInterrupt:
        pass
    finally:
        stop.set()
        connector.join(timeout=3.0)  # at most one connection attempt (1 s) in flight
        if snapshot is not None:
            Path(snapshot).parent.mkdir(parents=True, exist_ok=True)
            pygame.image.save(screen, str(snapshot))
        if report:
            import json

            wall = time.monotonic() - t0
            print(json.dumps({"frames": frames, "states": model.states_seen, "wall_s": round(wall, 3),
                              "cpu_s": round(time.process_time() - cpu0, 3), "priority": priority}), flush=True)
        signal.signal(signal.SIGTERM, previous)
        session = holder.get("session")
        if session is not None:
            for sub in holder.get("subs", ()):
                sub.undeclare()
            session.close()
        pygame.display.quit()
    return 0


def _live_overlay(model: LiveModel, controls: Controls, endpoint: str, colony: str, holder: dict) -> tuple:
    if model.state is None:
        if "session" not in holder:
            return ("waiting for colony state", f"connecting to {endpoint} ...")
        return ("waiting for colony state", f"colony {colony!r} at {endpoint}")
    reason = model.end_reason()
    if reason is not None:
        return ("ended", f"run {model.run}: {reason} - last frame kept (q quits)")
    if controls.paused:
        return ("paused", "space resumes")
    if model.last_state_wall is not None and time.monotonic() - model.last_state_wall > 5.0:
        return ("no state for 5 s", "the colony may have stopped")
    return ()


def run_replay(rec: Recording, speed: float = 10.0, size=(1100, 700), fps: float = 30.0,
               seconds: float | None = None, t_from: float | None = None, t_to: float | None = None,
               options: ViewOptions | None = None) -> int:
    """`pega replay DIR`: play a recording in the view's window at ``speed`` simulated s per wall s."""
    options = options or ViewOptions(title=f"replay {Path(rec.source).name}")
    screen = _open_window(size, f"pega replay - {rec.source}")
    controls = Controls(options)
    clock = pygame.time.Clock()
    lo = rec.t_start if t_from is None else t_from
    hi = rec.t_end if t_to is None else min(t_to, rec.t_end)
    t_play, last = lo, time.monotonic()
    t_end = time.monotonic() + seconds if seconds else float("inf")
    shown, overlay_key, dirty = None, None, True
    try:
        while not controls.quit and time.monotonic() < t_end:
            for event in pygame.event.get():
                dirty |= controls.handle(event, rec.states[rec.index_at(t_play)])
                if event.type == pygame.VIDEORESIZE:
                    screen = pygame.display.get_surface()
                if event.type == pygame.KEYDOWN:
                    i = rec.index_at(t_play)
                    if event.key == pygame.K_RIGHT:
                        t_play = rec.times[min(len(rec) - 1, i + 1)]
                    elif event.key == pygame.K_LEFT:
                        t_play = rec.times[max(0, i - 1)]
                    elif event.key == pygame.K_RIGHTBRACKET:
                        speed *= 2
                    elif event.key == pygame.K_LEFTBRACKET:
                        speed /= 2
                    elif event.key == pygame.K_HOME:
                        t_play = lo
                    dirty = True
            now = time.monotonic()
            if not controls.paused:
                t_play = min(hi, t_play + (now - last) * speed)
            last = now
            i = rec.index_at(t_play)
            if t_play >= hi:
                lines = ("end of recording", "Home restarts, q quits")
            elif controls.paused:
                lines = ("paused", "space resumes")
            else:
                lines = ()
            if i != shown or lines != overlay_key:
                dirty = True
            if dirty:
                rec.render(screen, i, options)
                draw_overlay(screen, list(lines), options)
                draw_hint(screen, f"{speed:g}x   " + REPLAY_HINT, options)
                pygame.display.flip()
                shown, overlay_key, dirty = i, lines, False
            clock.tick(fps)
    except KeyboardInterrupt:
        pass
    finally:
        pygame.display.quit()
    return 0


# -- headless export ----------------------------------------------------------------------------
def export(rec: Recording, indices: list[int], size=(900, 560), gif: Path | None = None,
           png_dir: Path | None = None, fps: float = 10.0, options: ViewOptions | None = None) -> int:
    """Render frames ``indices`` of ``rec`` with no screen into a GIF and/or PNG files (one frame per
    index at ``fps``; a repeated index lengthens the previous frame); returns the frames written."""
    headless()
    pygame.font.init()
    options = options or ViewOptions(title=f"pega  {Path(rec.source).name}")
    surface = pygame.Surface(size, 0, 32)
    if png_dir is not None:
        Path(png_dir).mkdir(parents=True, exist_ok=True)
    writer = GifWriter(fps) if gif is not None else None
    runs: list[list[int]] = []  # [frame index, repeat count]: a state shown twice is one longer frame
    for i in indices:
        if runs and runs[-1][0] == i:
            runs[-1][1] += 1
        else:
            runs.append([i, 1])
    for n, (i, repeat) in enumerate(runs):
        rec.render(surface, i, options)
        if png_dir is not None:
            pygame.image.save(surface, str(Path(png_dir) / f"frame-{n:05d}.png"))
        if writer is not None:
            writer.add(surface, repeat)
    if writer is not None:
        writer.save(Path(gif))
    return len(runs)


class GifWriter:
    """Frames on one 255-colour palette; a pixel unchanged since the previous frame is written as
    the transparent index 255 (frames are not disposed), which keeps the file small."""

    TRANSPARENT = 255

    def __init__(self, fps: float):
        self.fps = fps
        self._palette = None
        self._prev = None
        self._frames = []
        self._durations = []

    def add(self, surface: pygame.Surface, repeat: int = 1) -> None:
        import numpy as np
        from PIL import Image

        w, h = surface.get_size()
        rgb = np.frombuffer(pygame.image.tobytes(surface, "RGB"), np.uint8).reshape(h, w, 3)
        if self._palette is None:
            self._palette = np.array(_palette_colours(Image.fromarray(rgb, "RGB")), np.int32)
        idx = self._map(rgb)
        out = idx.copy()
        if self._prev is not None:
            out[idx == self._prev] = self.TRANSPARENT
        self._prev = idx
        frame = Image.fromarray(out, "P")
        frame.putpalette([int(v) for v in self._palette.ravel()] + [0, 0, 0])
        self._frames.append(frame)
        self._durations.append(max(20, round(1000 * repeat / self.fps)))

    def _map(self, rgb):
        """Each pixel to its nearest palette colour, exactly (Pillow's own mapping is approximate)."""
        import numpy as np

        packed = (rgb[..., 0].astype(np.int32) << 16) | (rgb[..., 1].astype(np.int32) << 8) | rgb[..., 2]
        uniq, inverse = np.unique(packed.ravel(), return_inverse=True)
        cols = np.stack([(uniq >> 16) & 255, (uniq >> 8) & 255, uniq & 255], axis=1)
        d = ((cols[:, None, :] - self._palette[None, :, :]) ** 2).sum(axis=2)
        return d.argmin(axis=1).astype(np.uint8)[inverse].reshape(rgb.shape[:2])

    def save(self, path: Path) -> None:
        if not self._frames:
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        first, rest = self._frames[0], self._frames[1:]
        first.save(path, save_all=True, append_images=rest, duration=self._durations,
                   loop=0, optimize=False, disposal=1, transparency=self.TRANSPARENT)


def _palette_colours(first) -> list[tuple[int, int, int]]:
    """255 colours: every colour the renderer uses, exactly (floor, walls, fitness scale, phases,
    text...), the rest from the first frame (anti-aliased edges, the lamp's glow)."""
    from PIL import Image

    exact = list(dict.fromkeys([
        BACKGROUND, FLOOR, GRID, WALL, BOX, BOX_EDGE, LAMP, LAMP_EDGE, UNKNOWN_FITNESS, DEAD_FILL, DEAD_MARK,
        HEADING, RAY_OFF, RAY_ON, LINK, BEACON, FOLLOW, PANEL, PANEL_RULE, TEXT, TEXT_DIM, CURVE_MEAN,
        CURVE_BEST, (40, 60, 80), *(c for c, _ in PHASE_RING.values()), *FITNESS_COLOURS]))
    n = 255 - len(exact)
    rest = first.quantize(colors=n, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).getpalette()
    rest = (rest + [0, 0, 0] * n)[: 3 * n]
    return exact + [tuple(rest[3 * k:3 * k + 3]) for k in range(n)]
