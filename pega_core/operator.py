"""The PEGA operator, exactly PEGA-SPEC §4, and the event names it reports."""

from __future__ import annotations

from typing import Literal

import numpy as np

Event = Literal["crossover", "best_bit", "mutation", "none"]
EVENTS: tuple[Event, ...] = ("crossover", "best_bit", "mutation", "none")

R_DEFAULT = 0.3
BEST_BIT_P_DEFAULT = 0.3


def mutation_probability(fitness: float, r: float = R_DEFAULT) -> float:
    """pm = R (100 - F) / 100."""
    return r * (100.0 - fitness) / 100.0


def pega_step(
    current: np.ndarray,
    current_fitness: float,
    best: np.ndarray,
    best_fitness: float,
    remote: np.ndarray | None,
    remote_fitness: float | None,
    rng: np.random.Generator,
    *,
    r: float = R_DEFAULT,
    best_bit_p: float = BEST_BIT_P_DEFAULT,
) -> tuple[np.ndarray, Event]:
    """Return (the next current string, the event that made it); inputs are not modified.

    - remote given and strictly fitter: copy one half (first = bits[:L//2] or second = bits[L//2:],
      50/50) of the remote into a copy of current -> "crossover";
    - else if best is strictly fitter and uniform() < best_bit_p: copy one random bit of best ->
      "best_bit";
    - else with probability R(100-Fc)/100 flip one random bit -> "mutation", otherwise "none".
    Random draws happen in that order and only when their branch is reached.
    """
    new = np.array(current, dtype=np.uint8, copy=True)
    n = len(new)
    if remote is not None and remote_fitness is not None and remote_fitness > current_fitness:
        if len(remote) != n:
            raise ValueError(f"remote string has {len(remote)} bits, current has {n}")
        half = slice(0, n // 2) if rng.random() < 0.5 else slice(n // 2, n)
        new[half] = remote[half]
        return new, "crossover"
    if best_fitness > current_fitness and rng.random() < best_bit_p:
        i = int(rng.integers(n))
        new[i] = best[i]
        return new, "best_bit"
    if rng.random() < mutation_probability(current_fitness, r):
        i = int(rng.integers(n))
        new[i] ^= 1
        return new, "mutation"
    return new, "none"
