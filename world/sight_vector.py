"""Line of sight between pairs of robots over a whole colony at once: exactly the decisions of
ScalarSensors.clear_line, with those within EPS of a blocker retaken by it. Split from
world.sensors_vector (its beacons and, through world.links_vector, the IR links use it)."""

from __future__ import annotations

import numpy as np

from . import geometry as geo
from .geometry import WALL_R, Neighbours, boxes_on_segments, robots_on_segments


def clear(vs, g: Neighbours, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Line of sight for each pair (a[k], b[k]) of robots within the longest range of the
    VectorSensors ``vs``: nothing but the two robots on the segment between their centres
    (boxes, walls and other robots, live or dead, block; the lamp does not)."""
    npairs = len(a)
    if npairs == 0:
        return np.zeros(0, dtype=bool)
    r, P = vs.cfg.robot_radius, g.P
    ax, ay = P[a, 0], P[a, 1]
    Dx, Dy = P[b, 0] - ax, P[b, 1] - ay
    len2 = Dx * Dx + Dy * Dy
    blocked = np.zeros(npairs, dtype=bool)
    amb = len2 == 0.0
    for hit, near in (robots_on_segments(g, a, b, Dx, Dy, len2, r, geo.EPS),
                      boxes_on_segments(g, vs._boxes, a, Dx, Dy, geo.EPS)):
        blocked |= hit
        amb |= near
    # walls: only a centre within the walls' radius of the boundary could see one
    lo = WALL_R + geo.EPS
    w, h = vs.cfg.arena_w, vs.cfg.arena_h
    for k in (a, b):
        x, y = P[k, 0], P[k, 1]
        amb |= (x < lo) | (x > w - lo) | (y < lo) | (y > h - lo)
    out = ~blocked
    for k in np.flatnonzero(amb & ~blocked).tolist():
        vs.fast_stats["los_exact"] += 1
        out[k] = vs.scalar.clear_line(int(a[k]), int(b[k]))
    return out
