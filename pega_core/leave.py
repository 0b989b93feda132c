"""Leaving an exchange before the next evaluation: the ``exchange_exit`` reading (BrainConfig).

The paper says only "Once found, robots faced each other and exchanged their current strings"
(§2.3); it does not say how they left. "stay": the next evaluation starts where the exchange
left the robots (facing each other within link range). "turn-away": first turn on the spot for
``exit_turn_s`` (about 180 deg). "separate": turn away, then drive forward with the pre-installed
avoidance for ``exit_drive_s`` (out of link range). Leaving is not part of the evaluation: it is
not metered and not in any fitness, but it costs simulated time.
"""

from __future__ import annotations

from dataclasses import dataclass

from .behaviours import Avoider, avoid_or
from .config import BrainConfig
from .interface import A_FORWARD as _FORWARD, Action, Sense

#: [interpretation] the turn is always to the left: two robots facing each other that both turn
#: left end up facing apart, and a fixed direction needs no random draw.
EXIT_TURN = Action.LEFT


@dataclass(slots=True)
class Exit:
    """Loops left of the two parts of a leave: the turn on the spot, then the drive."""

    turn_left: int = 0
    drive_left: int = 0

    @property
    def active(self) -> bool:
        return self.turn_left > 0 or self.drive_left > 0

    def start(self, cfg: BrainConfig) -> None:
        """Begin the leave the configuration's reading asks for ("stay": none)."""
        self.turn_left = cfg.ticks(cfg.exit_turn_s) if cfg.exchange_exit != "stay" else 0
        self.drive_left = cfg.ticks(cfg.exit_drive_s) if cfg.exchange_exit == "separate" else 0

    def action(self, sense: Sense, avoider: Avoider) -> Action:
        """This loop's motor action of the leave; counts the loop off. Call only while active."""
        if self.turn_left > 0:
            self.turn_left -= 1
            return EXIT_TURN
        self.drive_left -= 1
        return avoid_or(avoider, sense, lambda: _FORWARD)
