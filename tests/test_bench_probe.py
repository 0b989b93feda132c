"""bench/loop_sections.py, run as a user runs it: its probe reports every section of the loop."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_loop_sections_reports_each_section_once_per_tick(tmp_path):
    out = tmp_path / "sections.json"
    proc = subprocess.run([sys.executable, str(ROOT / "bench" / "loop_sections.py"), "--robots", "2",
                           "--generations", "1", "--transports", "inproc", "--json", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (row,) = json.loads(out.read_text())["rows"]
    assert row["error"] is None and row["ticks"] > 0
    calls = row["calls"]
    assert calls["colony.run_colony"] == 1
    assert calls["World.senses"] == calls["World.step"] == calls["InprocTransport.exchange"] == row["ticks"]
    us = row["us_per_tick"]
    assert us["colony.run_colony"][0] >= us["World.senses"][0] + us["World.step"][0]
    assert "whole tick" in proc.stdout


def test_loop_sections_refuses_an_unknown_transport():
    proc = subprocess.run([sys.executable, str(ROOT / "bench" / "loop_sections.py"), "--transports", "udp"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "--transports" in proc.stderr
