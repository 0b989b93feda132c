"""Pre-installed behaviours (robot firmware): obstacle avoidance, wandering, beacon seeking."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .interface import A_FORWARD as _FORWARD, A_LEFT as _LEFT, A_RIGHT as _RIGHT, A_STOP as _STOP
from .interface import Action, Sense

IR_STATES = ("both", "left", "right", "none")


def ir_state(left: bool, right: bool) -> str:
    """Name of an IR-pair situation."""
    if left and right:
        return "both"
    if left:
        return "left"
    if right:
        return "right"
    return "none"


@dataclass(slots=True)
class Avoider:
    """Hand-coded obstacle avoidance on the IR pair, with hysteresis.

    Turns away from the triggered side (right when both) and keeps turning that way until both
    are clear, then drives forward for ``escape`` loops (turning again the same way if anything
    triggers meanwhile), so it neither dithers in corners nor fights the task's own turns. [interpretation] the bumper alone does not
    trigger a turn: turning on the spot cannot free a round robot from a contact.
    """

    turn: Action | None = None
    hold: int = 0
    escape: int = 8

    def action(self, sense: Sense) -> Action | None:
        """The avoiding turn while anything is triggered, then ``escape`` loops forward; else None."""
        if sense.ir_left or sense.ir_right:
            if self.turn is None:
                self.turn = _LEFT if sense.ir_right and not sense.ir_left else _RIGHT
            self.hold = self.escape
            return self.turn
        if self.turn is not None and self.hold > 0:
            self.hold -= 1
            return _FORWARD
        self.turn = None
        return None

    def reset(self) -> None:
        """Forget the turn in progress: the next trigger chooses its side afresh."""
        self.turn, self.hold = None, 0


@dataclass(slots=True)
class Wander:
    """Random exploration: drive straight for a while, then spin on the spot to scan.

    Durations are drawn from the robot's own generator, so the walk is reproducible.
    """

    ticks_left: int = 0
    spinning: bool = False
    turn: Action = Action.LEFT

    def action(self, rng: np.random.Generator) -> Action:
        if self.ticks_left <= 0:
            self.spinning = not self.spinning
            self.ticks_left = int(rng.integers(15, 45)) if self.spinning else int(rng.integers(20, 60))
            self.turn = _LEFT if rng.random() < 0.5 else _RIGHT
        self.ticks_left -= 1
        return self.turn if self.spinning else _FORWARD


def avoid_or(avoider: Avoider, sense: Sense, otherwise: Callable[[], Action]) -> Action:
    """Avoidance overrides while triggered; else ``otherwise()`` (called only then)."""
    turn = avoider.action(sense)
    return turn if turn is not None else otherwise()


def beacon_seek(sense: Sense, avoider: Avoider, wander: Wander, rng: np.random.Generator) -> Action:
    """Hand-coded seeking: turn towards a seen beacon and wait facing it (a beacon is only seen
    within link range, so the other robot just has to face back); else avoid obstacles and wander."""
    if sense.beacon_left and sense.beacon_right:
        return _STOP
    if sense.beacon_left:
        return _LEFT
    if sense.beacon_right:
        return _RIGHT
    return avoid_or(avoider, sense, lambda: wander.action(rng))
