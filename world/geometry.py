"""Geometry of the arena, shared by the world and both sensor paths.

Contract: pure functions of their arguments (floats or numpy arrays), no pymunk queries, no state.
The constants are the arena's shape conventions: collision types of robots and static shapes, the
lamp's filter category (IR does not see the lamp) and the wall segments' radius.
``neighbours`` builds the vectorised path's pair structure from robot centres (k-d trees); the
caller caches it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pymunk

if TYPE_CHECKING:  # scipy.spatial costs ~0.35 s to import: only the vectorised path loads it
    from scipy.spatial import cKDTree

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


def neighbours(P: np.ndarray, reach: float, box_tree: cKDTree | None, box_reach: float) -> Neighbours:
    """The Neighbours of positions P (N, 2): robot pairs within reach, (robot, box) within box_reach."""
    from scipy.spatial import cKDTree

    n = len(P)
    if n >= 2:
        tree = cKDTree(P, balanced_tree=False, compact_nodes=False)
        pairs = tree.query_pairs(reach, output_type="ndarray")
    else:
        tree, pairs = None, np.zeros((0, 2), dtype=np.intp)
    src = np.concatenate([pairs[:, 0], pairs[:, 1]]).astype(np.intp)
    dst = np.concatenate([pairs[:, 1], pairs[:, 0]]).astype(np.intp)
    key = src.astype(np.uint16) if n <= 65536 else src  # radix sort for small ints
    order = np.argsort(key, kind="stable")
    src, dst = src[order], dst[order]
    dx, dy = P[dst, 0] - P[src, 0], P[dst, 1] - P[src, 1]
    indptr = np.searchsorted(src, np.arange(n + 1))
    if box_tree is not None and n:
        tree = tree if tree is not None else cKDTree(P)
        m = tree.sparse_distance_matrix(box_tree, box_reach, output_type="ndarray")
        o = np.argsort(m["i"].astype(np.uint16) if n <= 65536 else m["i"], kind="stable")
        box_src, box_id, box_d = m["i"][o].astype(np.intp), m["j"][o].astype(np.intp), m["v"][o]
    else:
        box_src = box_id = np.zeros(0, dtype=np.intp)
        box_d = np.zeros(0)
    box_indptr = np.searchsorted(box_src, np.arange(n + 1))
    return Neighbours(P.copy(), src, dst, dx, dy, np.sqrt(dx * dx + dy * dy), indptr,
                      box_src, box_id, box_d, box_indptr)


def expand(indptr: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each row r of ``rows`` the positions indptr[r]..indptr[r+1]-1: (row number, position)."""
    starts, counts = indptr[rows], indptr[rows + 1] - indptr[rows]
    total = int(counts.sum())
    owner = np.repeat(np.arange(len(rows)), counts)
    if total == 0:
        return owner, np.zeros(0, dtype=np.int64)
    first = np.cumsum(counts) - counts
    pos = np.arange(total) - np.repeat(first, counts) + np.repeat(starts, counts)
    return owner, pos


def segment_hits_rect(px, py, ux, uy, tmax, x0, x1, y0, y1) -> np.ndarray:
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


def robots_on_segments(g: Neighbours, a: np.ndarray, b: np.ndarray, Dx: np.ndarray, Dy: np.ndarray,
                       len2: np.ndarray, r: float, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """For each segment from robot a[k] along (Dx, Dy)[k] (squared length len2[k]) to robot b[k]:
    (another robot's circle surely crosses it, one is within ``eps`` of touching it)."""
    n = len(a)
    hit, near = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    own, pos = expand(g.indptr, a)
    keep = g.dst[pos] != b[own]
    own, pos = own[keep], pos[keep]
    if len(own):
        wx, wy = g.dx[pos], g.dy[pos]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.clip((wx * Dx[own] + wy * Dy[own]) / len2[own], 0.0, 1.0)
        d2 = (wx - t * Dx[own]) ** 2 + (wy - t * Dy[own]) ** 2
        y = d2 < max(r - eps, 0.0) ** 2
        u = (d2 <= (r + eps) ** 2) & ~y
        hit = np.bincount(own[y], minlength=n) > 0
        near = np.bincount(own[u], minlength=n) > 0
    return hit, near


def boxes_on_segments(g: Neighbours, boxes: np.ndarray, a: np.ndarray, Dx: np.ndarray, Dy: np.ndarray,
                      eps: float) -> tuple[np.ndarray, np.ndarray]:
    """For each segment from robot a[k] along (Dx, Dy)[k]: (a box near a[k] surely crosses it, one
    is within ``eps`` of it). ``boxes`` rows are (cx, cy, half side)."""
    n = len(a)
    hit, near = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    own, pos = expand(g.box_indptr, a)
    if len(own):
        bb = boxes[g.box_id[pos]]
        x0, x1, y0, y1 = bb[:, 0] - bb[:, 2], bb[:, 0] + bb[:, 2], bb[:, 1] - bb[:, 2], bb[:, 1] + bb[:, 2]
        px, py, ux, uy = g.P[a[own], 0], g.P[a[own], 1], Dx[own], Dy[own]
        y = segment_hits_rect(px, py, ux, uy, 1.0, x0 + eps, x1 - eps, y0 + eps, y1 - eps)
        u = segment_hits_rect(px, py, ux, uy, 1.0, x0 - eps, x1 + eps, y0 - eps, y1 + eps) & ~y
        hit = np.bincount(own[y], minlength=n) > 0
        near = np.bincount(own[u], minlength=n) > 0
    return hit, near
