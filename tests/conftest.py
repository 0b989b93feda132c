"""Shared fixtures: small, fast colony configurations and process clean-up by PID."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pytest

from services.config import ColonyConfig, from_dict

FAST = {"brain": {"eval_s": 8.0, "seek_s": 20.0}}


def fast_config(**run) -> ColonyConfig:
    """A colony whose generations last ~10-30 simulated seconds, for tests."""
    data = {k: dict(v) for k, v in FAST.items()}
    data["run"] = {"state_hz": 20.0, **run}
    return from_dict(data)


def records(path: Path, drop=("pid",)) -> list[dict]:
    """Records of a generations.jsonl without the wall-clock/process fields."""
    out = []
    for line in Path(path).read_text().splitlines():
        rec = json.loads(line)
        for k in drop:
            rec.pop(k, None)
        out.append(rec)
    return out


@pytest.fixture
def reaper():
    """Collects PIDs of started processes and SIGKILLs any still alive at the end."""
    pids: list[int] = []
    yield pids
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            pass
