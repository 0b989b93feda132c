"""Where a run's wall time goes (services/colony.py ``phases``): every tick counted once, under the
phase most robots were in, with the seeking phase of a PEGA run present."""

from __future__ import annotations

from pega.services.colony import run_colony
from pega.services.inproc import InprocTransport

from .conftest import fast_config


def test_every_tick_counts_once_under_the_majority_phase():
    cfg = fast_config(robots=3, generations=2, seed=3).resolved()
    res = run_colony(cfg, 0, InprocTransport(cfg, 0), lambda rec: None)
    assert sum(p["ticks"] for p in res.phases.values()) == res.ticks
    assert {"evaluate", "seek"} <= set(res.phases) <= {"evaluate", "seek", "exchange", "done"}
    # two 8 s evaluations (80 ticks each at 0.1 s) per robot; the robots drift out of step, so
    # the majority evaluates for about that long, not exactly
    assert 120 <= res.phases["evaluate"]["ticks"] <= res.ticks - res.phases["seek"]["ticks"]
    assert 0 < sum(p["wall_s"] for p in res.phases.values()) <= res.wall_s + 0.01
