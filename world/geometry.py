"""Geometry of the arena, shared by the world and both sensor paths.

Contract: pure functions of their arguments (floats or numpy arrays), no pymunk queries, no state.
The constants are the arena's shape conventions: collision types of robots and static shapes, the
lamp's filter category (IR does not see the lamp) and the wall segments' radius.
``neighbours`` builds the vectorised path's pair structure from robot centres (a uniform grid,
world.kernels); the caller caches it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk

ROBOT, STATIC = 1, 2
LAMP_CATEGORY = 0b100
SEEN_BY_IR = pymunk.ShapeFilter.ALL_MASKS() ^ LAMP_CATEGORY
WALL_R = 0.01  # wall segments' radius (m)
#: (read as geometry.EPS at each use, so that a test can widen it for every vectorised decision)
EPS = 1e-9  # vectorised decisions nearer than this to their threshold go to the scalar definition
PAD = 1e-6  # vectorised candidate searches reach this much further than any threshold


def ang_eps(a: np.ndarray) -> np.ndarray:
    """Margin for an angle computed from a (possibly large, unwrapped) heading a."""
    return EPS + 1e-13 * np.abs(a)


def wrap(a: float) -> float:
    """Angle a in [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def wrap_np(a: np.ndarray) -> np.ndarray:
    """Angles a in [-pi, pi), element-wise."""
    return np.remainder(a + math.pi, 2 * math.pi) - math.pi


@dataclass(slots=True)
class Neighbours:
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


def neighbours(P: np.ndarray, reach: float, box_xy: np.ndarray | None, box_reach: float) -> Neighbours:
    """The Neighbours of positions P (N, 2): robot pairs within reach, (robot, box) pairs whose box
    centre (``box_xy`` rows x, y) lies within box_reach; from world.kernels' uniform grid."""
    from . import kernels  # numba: only the vectorised path pays for its import

    n = len(P)
    src, dst, dx, dy, d, indptr = kernels.pairs_within(P, P, reach, True)
    if box_xy is not None and len(box_xy) and n:
        box_src, box_id, _, _, box_d, box_indptr = kernels.pairs_within(P, box_xy, box_reach, False)
    else:
        box_src = box_id = np.zeros(0, dtype=np.intp)
        box_d = np.zeros(0)
        box_indptr = np.zeros(n + 1, dtype=np.intp)
    return Neighbours(P.copy(), src, dst, dx, dy, d, indptr, box_src, box_id, box_d, box_indptr)


def wall_rects(w: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The four walls of a w x h arena: rectangles inside the capsules (x0, x1, y0, y1), rectangles
    around them, and their segments (x0, y0, x1, y1), bottom, right, top, left."""
    wr = WALL_R
    inner = np.array([[0, w, -wr, wr], [w - wr, w + wr, 0, h], [0, w, h - wr, h + wr],
                      [-wr, wr, 0, h]], dtype=float)
    outer = np.array([[-wr, w + wr, -wr, wr], [w - wr, w + wr, -wr, h + wr],
                      [-wr, w + wr, h - wr, h + wr], [-wr, wr, -wr, h + wr]], dtype=float)
    seg = np.array([[0, 0, w, 0], [w, 0, w, h], [w, h, 0, h], [0, h, 0, 0]], dtype=float)
    return inner, outer, seg
