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


def test_brain_step_bench_times_the_firmware_loop(tmp_path):
    out = tmp_path / "brain.json"
    proc = subprocess.run([sys.executable, str(ROOT / "bench" / "brain_step.py"), "--brains", "20", "--loops", "50",
                           "--rounds", "1", "--json", str(out)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    doc = json.loads(out.read_text())
    assert doc["us_per_step"] > 0 and doc["brains"] == 20 and "cpu" in doc["machine"]
    assert "Brain.step:" in proc.stdout


def test_brain_step_bench_refuses_a_zero_count():
    proc = subprocess.run([sys.executable, str(ROOT / "bench" / "brain_step.py"), "--loops", "0"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "--loops" in proc.stderr
