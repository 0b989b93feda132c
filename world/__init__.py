"""world: the pure simulation (pymunk arena, sensors, IR channel). No I/O, no message bus.

``World`` is imported on first use (PEP 562), so that a robot process, which only needs the
configuration's schema, never loads pymunk and scipy.
"""

from .config import WorldConfig

__all__ = ["World", "WorldConfig"]


def __getattr__(name: str):
    if name == "World":
        from .sim import World

        return World
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
