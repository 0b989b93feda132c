"""Arena layout: walls, box obstacles, the light and the robots' starting poses, drawn from the world's generator."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import WorldConfig


@dataclass(frozen=True, slots=True)
class Box:
    """An axis-aligned box obstacle: centre and half-size."""

    x: float
    y: float
    half: float


@dataclass(frozen=True, slots=True)
class Layout:
    """A drawn arena: obstacles, light position, and one (x, y, heading) per robot."""

    boxes: tuple[Box, ...]
    light: tuple[float, float]
    starts: tuple[tuple[float, float, float], ...]


def _clear(x: float, y: float, r: float, boxes, points, min_d: float) -> bool:
    if any(abs(x - b.x) < b.half + r and abs(y - b.y) < b.half + r for b in boxes):
        return False
    return all((x - px) ** 2 + (y - py) ** 2 >= min_d**2 for px, py in points)


def draw_layout(cfg: WorldConfig, n_robots: int, rng: np.random.Generator) -> Layout:
    """Place obstacles, the light and the robots without overlaps; raise ValueError if they cannot fit."""
    margin = cfg.robot_radius * 2
    boxes: list[Box] = []
    half = cfg.obstacle_size / 2
    for _ in range(cfg.obstacles):
        for _attempt in range(200):
            x = rng.uniform(half + 0.3, cfg.arena_w - half - 0.3)
            y = rng.uniform(half + 0.3, cfg.arena_h - half - 0.3)
            if all(abs(x - b.x) > b.half + half + 0.3 or abs(y - b.y) > b.half + half + 0.3
                   for b in boxes):
                boxes.append(Box(float(x), float(y), half))
                break
        else:
            raise ValueError(f"cannot place {cfg.obstacles} obstacles of {cfg.obstacle_size} m "
                             f"in a {cfg.arena_w}x{cfg.arena_h} m arena")
    for _attempt in range(1000):
        lx, ly = rng.uniform(0.3, cfg.arena_w - 0.3), rng.uniform(0.3, cfg.arena_h - 0.3)
        if _clear(lx, ly, cfg.lamp_radius + 0.1, boxes, [], 0):
            break
    else:
        raise ValueError(f"cannot place the lamp in a {cfg.arena_w}x{cfg.arena_h} m arena")
    points: list[tuple[float, float]] = [(float(lx), float(ly))]
    starts = []
    for _ in range(n_robots):
        for _attempt in range(10000):
            x = rng.uniform(margin, cfg.arena_w - margin)
            y = rng.uniform(margin, cfg.arena_h - margin)
            if _clear(x, y, cfg.robot_radius * 1.5, boxes, points, cfg.robot_radius * 3):
                break
        else:
            raise ValueError(f"cannot place {n_robots} robots in a {cfg.arena_w}x{cfg.arena_h} m arena")
        points.append((x, y))
        starts.append((float(x), float(y), float(rng.uniform(-np.pi, np.pi))))
    return Layout(tuple(boxes), (float(lx), float(ly)), tuple(starts))
