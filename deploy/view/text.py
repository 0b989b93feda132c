"""Text for the view: fonts and rendered strings, cached (a cache never changes a pixel)."""

from __future__ import annotations

import pygame

from .theme import TEXT


class TextCache:
    """Fonts by size and text surfaces by (string, size, colour)."""

    MAX = 4096  # cached strings; the cache is emptied when full

    def __init__(self):
        self._fonts: dict[int, pygame.font.Font] = {}
        self._text: dict[tuple, pygame.Surface] = {}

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
            if len(self._text) >= self.MAX:
                self._text.clear()
            surf = self._text[key] = self.font(size).render(s, True, colour)
        return surf

    def blit(self, target, s, pos, size=18, colour=TEXT, align="left") -> pygame.Rect:
        """Draw ``s`` at ``pos`` (its left, right or centre there, by ``align``); the rect drawn."""
        surf = self.text(s, size, colour)
        x, y = pos
        if align == "right":
            x -= surf.get_width()
        elif align == "center":
            x -= surf.get_width() // 2
        return target.blit(surf, (x, y))
