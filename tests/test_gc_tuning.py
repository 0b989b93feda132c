"""services/gc_tuning: the collector tuned for the colony loop only, and the process as it was after."""

from __future__ import annotations

import gc

from pega.deploy.launcher import launch
from pega.services.gc_tuning import YOUNG, long_lived, refreeze

from .conftest import fast_config


def test_long_lived_tunes_the_collector_within_the_block_and_restores_it():
    before = gc.get_threshold()
    assert gc.get_freeze_count() == 0
    with long_lived():
        assert gc.get_threshold()[0] >= YOUNG and gc.get_threshold()[1:] == before[1:]
        keep = [[i] for i in range(1000)]  # long-lived objects made after the block began
        refreeze()
        assert gc.get_freeze_count() >= len(keep), "refreeze did not freeze what is alive"
    assert gc.get_threshold() == before and gc.get_freeze_count() == 0


def test_a_colony_run_leaves_the_collector_as_it_found_it(tmp_path):
    before = gc.get_threshold()
    launch(fast_config(robots=2, generations=1, seed=1, transport="inproc"), tmp_path)
    assert gc.get_threshold() == before and gc.get_freeze_count() == 0


def test_refreeze_with_collect_frees_frozen_cycles_that_became_garbage():
    import weakref

    class Node:
        pass

    with long_lived():
        a = Node()
        a.self = a  # a cycle: only the collector frees it
        ref = weakref.ref(a)
        refreeze()
        del a
        gc.collect()
        assert ref() is not None, "a frozen cycle is not collected"
        refreeze(collect=True)
        assert ref() is None, "refreeze(collect=True) kept the garbage"
