"""Tasks: a string layout, the controller that executes a decoded string, and its fitness.

Layouts follow PEGA-SPEC §6 (fields in the order listed there, choices numbered as listed).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .behaviours import Avoider, Wander, avoid_or, beacon_seek, ir_state
from .genome import Field, Layout
from .interface import Action, Quadrant, Sense

MOTOR = ("forward", "left", "right")


@dataclass(slots=True)
class Meter:
    """Counts of one generation's evaluation, from which every fitness function is computed."""

    loops: int = 0
    light_front: int = 0
    ir_clear: int = 0
    seek_s: float | None = None

    def count(self, sense: Sense) -> None:
        self.loops += 1
        self.light_front += sense.light == Quadrant.FRONT
        self.ir_clear += not (sense.ir_left or sense.ir_right)

    @property
    def f_p(self) -> float:
        """Phototaxis F_P = 100 L / T."""
        return 100.0 * self.light_front / self.loops if self.loops else 0.0

    @property
    def f_a(self) -> float:
        """Obstacle avoidance F_A = 100 A / T."""
        return 100.0 * self.ir_clear / self.loops if self.loops else 0.0

    @property
    def f_rs(self) -> float:
        """Robot seeking F_RS = max(0, 100 - t); 0 when no link was made [interpretation]."""
        return max(0.0, 100.0 - self.seek_s) if self.seek_s is not None else 0.0


@dataclass(slots=True)
class Context:
    """Per-robot mutable controller state (wander phase, seeking cycle position)."""

    rng: np.random.Generator
    wander: Wander = field(default_factory=Wander)
    avoider: Avoider = field(default_factory=Avoider)
    cycle: int = 0


@dataclass(frozen=True, slots=True)
class Task:
    """A learnable competence. Subclasses override the three hooks."""

    name: str
    layout: Layout

    def eval_action(self, sense: Sense, choices: tuple[int, ...], ctx: Context) -> Action:
        raise NotImplementedError

    def eval_step(self, sense: Sense, choices: tuple[int, ...], ctx: Context, t_s: float) -> tuple[Action, bool]:
        """The evaluation-phase action ``t_s`` seconds into the evaluation, and whether the robot
        is seeking (beacon on, links accepted). Default: never seeking during evaluation."""
        return self.eval_action(sense, choices, ctx), False

    def seek_action(self, sense: Sense, choices: tuple[int, ...], ctx: Context) -> Action:
        """Default: the pre-installed seeking behaviour."""
        return beacon_seek(sense, ctx.avoider, ctx.wander, ctx.rng)

    def fitness(self, meter: Meter) -> float:
        raise NotImplementedError


def _motor_fields(names: tuple[str, ...]) -> tuple[Field, ...]:
    return tuple(Field(n, MOTOR) for n in names)


@dataclass(frozen=True, slots=True)
class Phototaxis(Task):
    """§3.1: brightest light front/right/back/left -> motor; avoidance overrides."""

    def eval_action(self, sense, choices, ctx):
        return avoid_or(ctx.avoider, sense, lambda: Action(choices[sense.light]))

    def fitness(self, meter):
        return meter.f_p


AVOID_ORDER = ("both", "left", "right", "none")


@dataclass(frozen=True, slots=True)
class Avoidance(Task):
    """§3.2: IR left&right / left / right / none -> motor; no pre-installed avoidance."""

    def eval_action(self, sense, choices, ctx):
        return Action(choices[AVOID_ORDER.index(ir_state(sense.ir_left, sense.ir_right))])

    def fitness(self, meter):
        return meter.f_a


SEEK_ORDER = ("left", "right", "both")


@dataclass(frozen=True, slots=True)
class Seeking(Task):
    """§3.3: beacon left / right / both -> motor; none -> a cycle of 4 motor actions.

    [interpretation] the evaluation phase is a pre-installed wander (with avoidance) that
    separates the robots again after an exchange; the string drives the seek phase, which
    is what F_RS measures.
    """

    def eval_action(self, sense, choices, ctx):
        return avoid_or(ctx.avoider, sense, lambda: ctx.wander.action(ctx.rng))

    def seek_action(self, sense, choices, ctx):
        return avoid_or(ctx.avoider, sense, lambda: self._learned_seek(sense, choices, ctx))

    @staticmethod
    def _learned_seek(sense: Sense, choices: tuple[int, ...], ctx: Context) -> Action:
        seen = ir_state(sense.beacon_left, sense.beacon_right)
        if seen != "none":
            ctx.cycle = 0
            return Action(choices[SEEK_ORDER.index(seen)])
        action = Action(choices[3 + ctx.cycle % 4])
        ctx.cycle += 1
        return action

    def fitness(self, meter):
        return meter.f_rs


SELECT_ORDER = ("left", "right", "both", "none")
BEHAVIOURS = ("avoidance", "phototaxis")
GOOD_PHOTOTAXIS = (Action.FORWARD, Action.RIGHT, Action.LEFT, Action.LEFT)  # front/right/back/left


@dataclass(frozen=True, slots=True)
class Selection(Task):
    """§4.1: IR left / right / both / none -> run hand-coded avoidance or phototaxis."""

    def eval_action(self, sense, choices, ctx):
        state = ir_state(sense.ir_left, sense.ir_right)
        if BEHAVIOURS[choices[SELECT_ORDER.index(state)]] == "avoidance":
            return avoid_or(ctx.avoider, sense, lambda: Action.FORWARD)
        return GOOD_PHOTOTAXIS[sense.light]

    def fitness(self, meter):
        return (meter.f_p + meter.f_a) / 2.0


TASKS: dict[str, Task] = {
    "phototaxis": Phototaxis(
        "phototaxis", Layout(_motor_fields(("light_front", "light_right", "light_back", "light_left")))
    ),
    "avoidance": Avoidance(
        "avoidance", Layout(_motor_fields(("ir_both", "ir_left", "ir_right", "ir_none")))
    ),
    "seeking": Seeking(
        "seeking",
        Layout(_motor_fields(("beacon_left", "beacon_right", "beacon_both",
                              "none_1", "none_2", "none_3", "none_4"))),
    ),
    "selection": Selection(
        "selection",
        Layout(tuple(Field(f"ir_{s}", BEHAVIOURS) for s in SELECT_ORDER)),
    ),
}


def get_task(name: str) -> Task:
    """The task called ``name``; ValueError listing the known ones otherwise."""
    try:
        return TASKS[name]
    except KeyError:
        raise ValueError(f"unknown task {name!r}; known: {', '.join(sorted(TASKS))}") from None
