"""Configuration of the simulated arena, bodies, sensors and IR link (PEGA-SPEC §1 defaults)."""

from __future__ import annotations

import math
from dataclasses import dataclass


ARENAS = ("random", "open", "cluttered")


@dataclass(frozen=True, slots=True)
class WorldConfig:
    """Everything the world simulation needs; lengths in metres, angles in degrees."""

    arena_w: float = 3.0
    arena_h: float = 3.0
    arena: str = "random"
    open_radius: float = 0.8
    ring_radius: float = 0.55
    obstacles: int = 3
    obstacle_size: float = 0.3
    lamp_radius: float = 0.15
    tick_s: float = 0.1
    substeps: int = 5
    robot_radius: float = 0.08
    speed: float = 0.15
    turn_rate: float = 1.5
    ir_angle_deg: float = 30.0
    ir_cone_deg: float = 10.0
    ir_range: float = 0.30
    ir_threshold: float = 0.20
    beacon_range: float = 1.0
    beacon_centre_deg: float = 20.0
    beacon_half_deg: float = 35.0
    link_range: float = 1.0
    link_facing_deg: float = 30.0
    baud: float = 200.0
    bits_per_byte: int = 10
    max_frame_bytes: int = 64
    bit_error_rate: float = 0.0
    frame_loss_rate: float = 0.0
    sensor_faults: tuple[str, ...] = ()

    def frame_ticks(self, n_bytes: int) -> int:
        """Control loops a frame of n bytes occupies the link: ceil(n * bits_per_byte / baud / dt)."""
        return max(1, math.ceil(n_bytes * self.bits_per_byte / self.baud / self.tick_s - 1e-9))

    def validate(self) -> None:
        """Raise ValueError naming the first bad value."""
        for name in ("arena_w", "arena_h", "tick_s", "robot_radius", "speed", "turn_rate",
                     "ir_range", "ir_threshold", "beacon_range", "link_range", "baud",
                     "obstacle_size"):
            if not getattr(self, name) > 0:
                raise ValueError(f"world.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("substeps", "bits_per_byte", "max_frame_bytes"):
            if getattr(self, name) < 1:
                raise ValueError(f"world.{name} must be >= 1, got {getattr(self, name)!r}")
        if self.arena not in ARENAS:
            raise ValueError(f"world.arena must be one of {', '.join(ARENAS)}, got {self.arena!r}")
        if self.obstacles < 0:
            raise ValueError(f"world.obstacles must be >= 0, got {self.obstacles!r}")
        if not 0.0 <= self.bit_error_rate <= 1.0:
            raise ValueError(f"world.bit_error_rate must be in [0, 1], got {self.bit_error_rate!r}")
        if not 0.0 <= self.frame_loss_rate <= 1.0:
            raise ValueError(f"world.frame_loss_rate must be in [0, 1], got {self.frame_loss_rate!r}")
        from .faults import parse_fault

        for spec in self.sensor_faults:
            parse_fault(spec)
        if self.ir_threshold > self.ir_range:
            raise ValueError("world.ir_threshold must not exceed world.ir_range")
