"""world: the pure simulation (pymunk arena, sensors, IR channel). No I/O, no message bus."""

from .config import WorldConfig
from .sim import World

__all__ = ["World", "WorldConfig"]
