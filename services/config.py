"""The colony's full configuration: [run], [world] and [brain] sections, TOML in and out.

Every value is checked on load; a bad one raises ``ConfigError`` whose message names it.
``run.tick_s``, ``run.task`` and ``run.generations`` are the single source of those values
for the world and the brains.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from pega_core.config import BrainConfig
from pega_core.tasks import get_task
from world.config import WorldConfig

from .keys import check_colony

TRANSPORTS = ("zenoh", "inproc")


class ConfigError(ValueError):
    """A configuration value that cannot be used; the message names it."""


#: [run] values and their least allowed value.
_RUN_AT_LEAST = {"robots": 1, "generations": 1, "runs": 1, "seed": 0, "sim_minutes": 0, "density": 0,
                 "record_every": 0, "lease_ms": 200, "checkpoint_every": 0, "rejoin_grace_s": 0,
                 "max_ticks": 0}


@dataclass(frozen=True, slots=True)
class RunConfig:
    """What to run: task, colony size, length, seeds, transport."""

    task: str = "phototaxis"
    robots: int = 2
    generations: int = 30
    seed: int = 1
    runs: int = 1
    transport: str = "zenoh"
    colony: str = "default"
    tick_s: float = 0.1
    state_hz: float = 30.0
    record_every: int = 0
    sim_minutes: float = 0.0
    density: float = 0.0
    join_timeout_s: float = 60.0
    lease_ms: int = 1500
    max_ticks: int = 0
    checkpoint_every: int = 0
    orphan_timeout_s: float = 30.0
    rejoin_grace_s: float = 10.0
    act_timeout_s: float = 5.0  # wall seconds a robot may take to answer a sense before it is treated as dead

    def validate(self) -> None:
        for name, low in _RUN_AT_LEAST.items():
            if getattr(self, name) < low:
                raise ConfigError(f"run.{name} must be >= {low}, got {getattr(self, name)}")
        for name in ("tick_s", "orphan_timeout_s"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"run.{name} must be > 0, got {getattr(self, name)}")
        if not (self.act_timeout_s > 0 and math.isfinite(self.act_timeout_s)):
            raise ConfigError(f"run.act_timeout_s must be > 0 and finite, got {self.act_timeout_s}")
        if self.transport not in TRANSPORTS:
            raise ConfigError(f"run.transport must be one of {', '.join(TRANSPORTS)}, got {self.transport!r}")
        try:
            get_task(self.task)
            check_colony(self.colony)
        except ValueError as exc:
            raise ConfigError(f"run: {exc}") from None


@dataclass(frozen=True, slots=True)
class ColonyConfig:
    """The resolved configuration of a colony run."""

    run: RunConfig = field(default_factory=RunConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    brain: BrainConfig = field(default_factory=BrainConfig)

    def resolved(self) -> "ColonyConfig":
        """Copy the run's task, generations and tick into world and brain, size the arena for
        ``run.density`` (robots per m², obstacles scaled with the area), then validate all."""
        world = self.world
        if self.run.density > 0:
            side = math.sqrt(self.run.robots / self.run.density)
            scale = side * side / (world.arena_w * world.arena_h)
            world = replace(world, arena_w=side, arena_h=side, obstacles=round(world.obstacles * scale))
        out = ColonyConfig(
            self.run,
            replace(world, tick_s=self.run.tick_s),
            replace(self.brain, task=self.run.task, generations=self.run.generations,
                    tick_s=self.run.tick_s),
        )
        out.run.validate()
        try:
            out.world.validate()
            out.brain.validate()
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        return out

    def with_run(self, **changes) -> "ColonyConfig":
        """A copy with some [run] values changed (None values are ignored), resolved."""
        changes = {k: v for k, v in changes.items() if v is not None}
        return replace(self, run=replace(self.run, **changes)).resolved()

    @property
    def max_ticks(self) -> int:
        """Tick limit: the configured one, the simulated-time budget, or a generous bound."""
        if self.run.max_ticks:
            return self.run.max_ticks
        if self.run.sim_minutes:
            return int(round(self.run.sim_minutes * 60 / self.run.tick_s))
        b = self.brain
        per_gen = b.eval_s + b.seek_s + b.exchange_timeout_s * 2
        return int(self.run.generations * per_gen / self.run.tick_s * 3) + 1000


SECTIONS = {"run": RunConfig, "world": WorldConfig, "brain": BrainConfig}
DERIVED = {"world": {"tick_s"}, "brain": {"task", "generations", "tick_s"}}


def _coerce(section: str, f: dataclasses.Field, value):
    want = type(f.default)
    if want is tuple:
        if type(value) is not list or any(type(v) is not str for v in value):
            raise ConfigError(f"{section}.{f.name} must be a list of strings, got {value!r}")
        return tuple(value)
    if want is float and type(value) is int:
        return float(value)
    if type(value) is not want:
        raise ConfigError(f"{section}.{f.name} must be {want.__name__}, got {value!r}")
    return value


def from_dict(data: dict) -> ColonyConfig:
    """Build and validate a config from parsed TOML; unknown sections or keys are errors."""
    parts = {}
    for section, value in data.items():
        if section not in SECTIONS:
            raise ConfigError(f"unknown config section [{section}]; known: {', '.join(SECTIONS)}")
        if not isinstance(value, dict):
            raise ConfigError(f"config section [{section}] must be a table")
    for section, cls in SECTIONS.items():
        given = dict(data.get(section, {}))
        known = {f.name: f for f in fields(cls)}
        kwargs = {}
        for key, value in given.items():
            if key not in known or key in DERIVED.get(section, ()):
                hint = " (set it in [run])" if key in DERIVED.get(section, ()) else ""
                raise ConfigError(f"unknown config key {section}.{key}{hint}")
            kwargs[key] = _coerce(section, known[key], value)
        parts[section] = cls(**kwargs)
    return ColonyConfig(**parts).resolved()


def load(path: str | Path) -> ColonyConfig:
    """Read a TOML config file."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read config {path}: {exc.strerror}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config {path} is not valid TOML: {exc}") from None
    return from_dict(data)


def _toml_value(v) -> str:
    if isinstance(v, tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return repr(v)


def to_toml(cfg: ColonyConfig) -> str:
    """The full resolved configuration as TOML (derived keys omitted: they come from [run])."""
    lines = ["# pega colony configuration (fully resolved)"]
    for section in SECTIONS:
        obj = getattr(cfg, section)
        lines.append(f"\n[{section}]")
        for f in fields(obj):
            if f.name not in DERIVED.get(section, ()):
                lines.append(f"{f.name} = {_toml_value(getattr(obj, f.name))}")
    return "\n".join(lines) + "\n"
