"""Configuration of the robot firmware (the brain). Every number here is a default of PEGA-SPEC."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class BrainConfig:
    """What every robot's firmware needs to know; identical on all robots of a colony."""

    task: str = "phototaxis"
    method: str = "pega"
    generations: int = 30
    tick_s: float = 0.1
    eval_s: float = 40.0
    seek_s: float = 60.0
    r: float = 0.3
    best_bit_p: float = 0.3
    hello_period_s: float = 1.0
    retry_s: float = 1.5
    max_retries: int = 4
    exchange_timeout_s: float = 15.0
    pgta_rate: float = 0.5

    def ticks(self, seconds: float) -> int:
        """Whole control loops in ``seconds`` (at least one)."""
        return max(1, int(round(seconds / self.tick_s)))

    def validate(self) -> None:
        """Raise ValueError naming the first bad value."""
        positive = ("generations", "tick_s", "eval_s", "seek_s", "hello_period_s", "retry_s",
                    "exchange_timeout_s")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"brain.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("r", "best_bit_p"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"brain.{name} must be in [0, 1], got {getattr(self, name)!r}")
        from .baselines import METHODS

        if self.method not in METHODS:
            raise ValueError(f"brain.method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.pgta_rate < 0:
            raise ValueError(f"brain.pgta_rate must be >= 0, got {self.pgta_rate!r}")
        if self.max_retries < 0:
            raise ValueError(f"brain.max_retries must be >= 0, got {self.max_retries!r}")
