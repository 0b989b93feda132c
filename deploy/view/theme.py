"""The view's colours: arena, robots (fitness fill, phase ring), panel. No pygame here."""

from __future__ import annotations

PHASES = ("evaluating", "seeking", "exchanging", "done")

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
#: phase -> (ring colour, ring width in px)
PHASE_RING = {0: ((30, 30, 34), 1), 1: (BEACON, 2), 2: ((220, 40, 210), 3), 3: ((160, 160, 160), 1)}
PANEL = (26, 28, 33)
PANEL_RULE = (60, 63, 72)
FOLLOW_ROW = (40, 60, 80)  # the followed robot's row in the panel's table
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


#: Every opaque colour the renderer draws with (a GIF's palette holds them exactly).
DRAWN_COLOURS = tuple(dict.fromkeys([
    BACKGROUND, FLOOR, GRID, WALL, BOX, BOX_EDGE, LAMP, LAMP_EDGE, UNKNOWN_FITNESS, DEAD_FILL, DEAD_MARK,
    HEADING, RAY_OFF, RAY_ON, LINK, BEACON, FOLLOW, PANEL, PANEL_RULE, TEXT, TEXT_DIM, CURVE_MEAN,
    CURVE_BEST, FOLLOW_ROW, *(c for c, _ in PHASE_RING.values()), *FITNESS_COLOURS]))
