"""Per-robot sensor faults (like the paper's one faulty IR sensor), applied to each Sense.

A fault is written "ROBOT:SENSOR:MODE[:ARG]":
    SENSOR  ir_left, ir_right, bumper, beacon_left, beacon_right (booleans) or light (quadrant)
    MODE    dead      — always reads False (light: always 0, front... see below)
            stuck     — always reads ARG (booleans: 1/0; light: quadrant 0-3)
            noisy     — a boolean flips with probability ARG each loop; light becomes a random
                        quadrant with probability ARG
Examples: "3:ir_left:dead", "0:light:stuck:2", "5:ir_right:noisy:0.2".
A dead light sensor reads quadrant 2 (back: no light seen in front).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from pega.core.interface import Sense

BOOL_SENSORS = ("ir_left", "ir_right", "bumper", "beacon_left", "beacon_right")
SENSORS = (*BOOL_SENSORS, "light")
MODES = ("dead", "stuck", "noisy")


@dataclass(frozen=True, slots=True)
class Fault:
    """One faulty sensor of one robot."""

    robot: int
    sensor: str
    mode: str
    arg: float = 0.0

    def __str__(self) -> str:
        return f"{self.robot}:{self.sensor}:{self.mode}" + (f":{self.arg:g}" if self.mode != "dead" else "")


def parse_fault(text: str) -> Fault:
    """Parse "ROBOT:SENSOR:MODE[:ARG]"; ValueError naming what is wrong."""
    parts = text.split(":")
    if len(parts) not in (3, 4):
        raise ValueError(f"sensor fault {text!r} must look like ROBOT:SENSOR:MODE[:ARG]")
    try:
        robot = int(parts[0])
    except ValueError:
        raise ValueError(f"sensor fault {text!r}: robot must be an integer") from None
    sensor, mode = parts[1], parts[2]
    if sensor not in SENSORS:
        raise ValueError(f"sensor fault {text!r}: sensor must be one of {', '.join(SENSORS)}")
    if mode not in MODES:
        raise ValueError(f"sensor fault {text!r}: mode must be one of {', '.join(MODES)}")
    if mode == "dead":
        return Fault(robot, sensor, mode)
    if len(parts) != 4:
        raise ValueError(f"sensor fault {text!r}: {mode} needs an argument")
    try:
        arg = float(parts[3])
    except ValueError:
        raise ValueError(f"sensor fault {text!r}: argument must be a number") from None
    ok = (0 <= arg <= 1) if mode == "noisy" else (arg in (0, 1) if sensor != "light" else arg in (0, 1, 2, 3))
    if not ok:
        raise ValueError(f"sensor fault {text!r}: argument out of range")
    return Fault(robot, sensor, mode, arg)


def faults_by_robot(specs: tuple[str, ...]) -> dict[int, tuple[Fault, ...]]:
    out: dict[int, list[Fault]] = {}
    for spec in specs:
        f = parse_fault(spec)
        out.setdefault(f.robot, []).append(f)
    return {k: tuple(v) for k, v in out.items()}


def apply(sense: Sense, faults: tuple[Fault, ...], rng: np.random.Generator) -> Sense:
    """The sense a robot with these faulty sensors reads (draws from ``rng`` only for noisy ones)."""
    changes = {}
    for f in faults:
        if f.sensor == "light":
            if f.mode == "dead":
                changes["light"] = 2
            elif f.mode == "stuck":
                changes["light"] = int(f.arg)
            elif rng.random() < f.arg:
                changes["light"] = int(rng.integers(4))
        else:
            current = changes.get(f.sensor, getattr(sense, f.sensor))
            if f.mode == "dead":
                changes[f.sensor] = False
            elif f.mode == "stuck":
                changes[f.sensor] = bool(f.arg)
            elif rng.random() < f.arg:
                changes[f.sensor] = not current
    return replace(sense, **changes) if changes else sense
