"""Headless export of a recording (`pega replay --gif / --png-dir`): frames drawn with no screen,
written as PNG files or one GIF on a shared 255-colour palette."""

from __future__ import annotations

import os
from pathlib import Path

import pygame

from .geometry import ViewOptions
from .recording import Recording
from .render import render_recorded
from .theme import DRAWN_COLOURS


def headless() -> None:
    """Render without a screen: SDL's dummy video driver (set before pygame.display is used)."""
    os.environ["SDL_VIDEODRIVER"] = "dummy"
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")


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
        render_recorded(surface, rec, i, options)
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

    exact = list(DRAWN_COLOURS)
    n = 255 - len(exact)
    rest = first.quantize(colors=n, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).getpalette()
    rest = (rest + [0, 0, 0] * n)[: 3 * n]
    return exact + [tuple(rest[3 * k:3 * k + 3]) for k in range(n)]
