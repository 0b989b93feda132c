"""The keys of the live and the replay window: pause, zoom, follow a robot, quit."""

from __future__ import annotations

import time

import pygame

from .geometry import ViewOptions
from .model import robot_ids

ZOOMS = (1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)
LIVE_HINT = "space pause   +/- zoom   0-9/Tab follow   a all   q quit"
REPLAY_HINT = "space pause   <-/-> step   [/] speed   Home restart   +/- zoom   0-9/Tab follow   q quit"


class Controls:
    """Keys common to the live and the replay window. ``handle`` returns True if the frame changed."""

    def __init__(self, options: ViewOptions):
        self.options = options
        self.paused = False
        self.quit = False
        self._digits = ""
        self._digits_t = 0.0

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
            ids = robot_ids(state)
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
            ids = robot_ids(state)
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
