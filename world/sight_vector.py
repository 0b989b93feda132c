"""Line of sight between pairs of robots over a whole colony at once: exactly the decisions of
ScalarSensors.clear_line, with those within EPS of a blocker retaken by it (the pairs' loop is
compiled: world.kernels.segments_blocked). Split from
world.sensors_vector (its beacons and, through world.links_vector, the IR links use it)."""

from __future__ import annotations

import numpy as np

from . import geometry as geo
from .geometry import WALL_R, Neighbours


def clear(vs, g: Neighbours, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Line of sight for each pair (a[k], b[k]) of robots within the longest range of the
    VectorSensors ``vs``: nothing but the two robots on the segment between their centres
    (boxes, walls and other robots, live or dead, block; the lamp does not)."""
    npairs = len(a)
    if npairs == 0:
        return np.zeros(0, dtype=bool)
    from . import kernels  # numba: only the vectorised path pays for its import

    r, eps = vs.cfg.robot_radius, geo.EPS
    blocked, amb = kernels.segments_blocked(
        g.P, np.ascontiguousarray(a, dtype=np.intp), np.ascontiguousarray(b, dtype=np.intp), g.indptr, g.dst,
        g.dx, g.dy, g.box_indptr, g.box_id, vs._boxes, max(r - eps, 0.0) ** 2, (r + eps) ** 2, eps,
        WALL_R + eps, vs.cfg.arena_w, vs.cfg.arena_h)
    out = ~blocked
    for k in np.flatnonzero(amb & ~blocked).tolist():
        vs.fast_stats["los_exact"] += 1
        out[k] = vs.scalar.clear_line(int(a[k]), int(b[k]))
    return out
