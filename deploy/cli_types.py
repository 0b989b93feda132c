"""The CLI's leaf module: argument types, the one-line-error parser, and typed option objects.

Nothing here imports the rest of deploy/, so the subcommand modules (cli, experiments,
view_cli, sweep) can all use it without importing each other. Subcommands read their options
from the frozen dataclasses below, built once from the parsed arguments by ``from_args``:
an option a parser does not define gets its default instead of an ``AttributeError``.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, fields
from pathlib import Path


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message: str):  # noqa: D102
        self.exit(2, f"{self.prog}: error: {message}\n")


def int_at_least(minimum: int):
    """An argparse type: an integer >= minimum, with a message naming the bound."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}")
        return value
    return parse


def float_above(minimum: float, strict: bool):
    """An argparse type: a finite number > minimum (strict) or >= minimum."""
    sign = ">" if strict else ">="

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        ok = math.isfinite(value) and (value > minimum if strict else value >= minimum)
        if not ok:
            raise argparse.ArgumentTypeError(f"expected a number {sign} {minimum:g}, got {text!r}")
        return value
    return parse


positive_int, nonneg_int = int_at_least(1), int_at_least(0)
positive_float, nonneg_float = float_above(0.0, True), float_above(0.0, False)


def endpoint(text: str) -> str:
    """An argparse type: a loopback-or-explicit Zenoh endpoint (services.bus.check_endpoint)."""
    from pega.services.bus import check_endpoint

    try:
        return check_endpoint(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def scheduler_address(text: str) -> str:
    """An argparse type: a Dask scheduler address, tcp://HOST:PORT (or tls://HOST:PORT)."""
    scheme, sep, rest = text.partition("://")
    host, colon, port = rest.rpartition(":")
    if sep and scheme in ("tcp", "tls") and colon and host and port.isdigit() and 0 < int(port) < 65536:
        return text
    raise argparse.ArgumentTypeError(f"expected a Dask scheduler address tcp://HOST:PORT, got {text!r}")


class CommandFailed(Exception):
    """A command that could not finish (not a bad argument): one line on stderr, exit code 1."""


def colony_name(text: str) -> str:
    """An argparse type: a colony name usable in key expressions."""
    from pega.services.keys import check_colony

    try:
        return check_colony(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def window_size(text: str) -> tuple[int, int]:
    """An argparse type: WIDTHxHEIGHT, at least 320x200."""
    w, sep, h = text.lower().partition("x")
    if sep and w.isdigit() and h.isdigit() and 320 <= int(w) <= 8192 and 200 <= int(h) <= 8192:
        return int(w), int(h)
    raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT (at least 320x200), got {text!r}")


class Options:
    """Mixin of the option dataclasses: built from an argparse namespace by field name."""

    @classmethod
    def from_args(cls, args: argparse.Namespace, **override):
        """Take every field the namespace has; the rest keep their defaults; ``override`` wins."""
        given = {f.name: getattr(args, f.name) for f in fields(cls) if hasattr(args, f.name)}
        return cls(**{**given, **override})


@dataclass(frozen=True, slots=True)
class LaunchOptions(Options):
    """How to launch a configured colony: where, how many at once, which extras."""

    out: Path | None = None
    jobs: int = 1
    quiet: bool = False
    force: bool = False
    resume: Path | None = None
    listen: str | None = None
    connect: str | None = None
    remote_ids: str | None = None
    secure: bool = False
    tls: bool = False
    express: bool = False  # Zenoh express publishers on the sense and act paths
    view: bool = False
    restart_dead: bool = False
    scheduler: str | None = None  # a Dask scheduler to run on (deploy/cluster.py); None: here


@dataclass(frozen=True, slots=True)
class RunChanges(Options):
    """The [run] values a command line may set on top of a config file (None: keep)."""

    config: Path | None = None
    task: str | None = None
    robots: int | None = None
    generations: int | None = None
    method: str | None = None
    seed: int | None = None
    runs: int | None = None
    transport: str | None = None
    colony: str | None = None
    record: int | None = None
    checkpoint: int | None = None
    density: float | None = None

    def given(self) -> list[str]:
        """The options that were set, as --flags (for --resume, which refuses them)."""
        return [f"--{f.name}" for f in fields(self) if getattr(self, f.name) is not None]


@dataclass(frozen=True, slots=True)
class ReproduceOptions(Options):
    """`pega reproduce`: which experiments, how big, where."""

    out: Path
    jobs: int = 2
    transport: str = "inproc"
    runs: int | None = None
    generations: int | None = None
    seed: int | None = None
    only: str | None = None
    force: bool = False
    quiet: bool = False
    scheduler: str | None = None  # a Dask scheduler to run on (deploy/cluster.py); None: here


@dataclass(frozen=True, slots=True)
class SweepOptions(Options):
    """`pega sweep`: the grid of methods x colony sizes and its budget."""

    out: Path
    task: str = "phototaxis"
    sizes: str = "1,2,4,8"
    method: str = "pega,pgta,single,random"
    runs: int = 10
    generations: int = 30
    seed: int = 1
    config: Path | None = None
    density: float | None = None
    arena: str | None = None
    transport: str = "inproc"
    jobs: int = 2
    force: bool = False
    quiet: bool = False
    scheduler: str | None = None  # a Dask scheduler to run on (deploy/cluster.py); None: here


@dataclass(frozen=True, slots=True)
class LandscapeOptions(Options):
    """`pega landscape`: which experiment, how many strings and episodes, from which start."""

    experiment: str
    out: Path
    episodes: int = 10
    sample: int | None = None
    seed: int = 1
    start: str = "random"
    jobs: int = 2
    force: bool = False
    quiet: bool = False


@dataclass(frozen=True, slots=True)
class AblateOptions(Options):
    """`pega ablate`: experiments x every combination of --set values."""

    experiment: str
    out: Path
    set: tuple[str, ...] = ()
    runs: int | None = None
    generations: int | None = None
    seed: int | None = None
    jobs: int = 2
    force: bool = False
    quiet: bool = False


@dataclass(frozen=True, slots=True)
class ReevalOptions(Options):
    """`pega reeval`: the final best strings of a run (or of every experiment of a reproduction)
    against random strings, in fresh episodes."""

    path: Path
    episodes: int = 5
    random: int = 20
    seed: int = 1
    jobs: int = 2
    force: bool = False
    quiet: bool = False
