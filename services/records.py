"""Run directories: generations.jsonl (one flushed line per record), summary.json, merging runs."""

from __future__ import annotations

import json
import os
from pathlib import Path

from pega_core.interface import GenerationRecord

from .wire import record_to_dict

WALL_FIELDS = ("pid",)


def run_dir(out: Path, run: int) -> Path:
    """Where run ``run`` of a colony writes its own files."""
    return Path(out) / "runs" / f"{run:03d}"


class RecordWriter:
    """Appends generation records as JSON lines, flushing each, so a crash loses at most one line."""

    def __init__(self, path: Path):
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self._f = open(path, "w", encoding="utf-8")
        self.count = 0

    def write(self, record: GenerationRecord) -> None:
        self._f.write(json.dumps(record_to_dict(record)) + "\n")
        self._f.flush()
        self.count += 1

    def close(self) -> None:
        self._f.close()


class StateRecorder:
    """Appends state snapshots to a msgpack stream (``states.msgpack``), flushing each."""

    def __init__(self, path: Path):
        import msgpack

        self._packer = msgpack.Packer(use_bin_type=True)
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self._f = open(path, "wb")
        self.count = 0

    def write(self, snapshot: dict) -> None:
        self._f.write(self._packer.pack(snapshot))
        self._f.flush()
        self.count += 1

    def close(self) -> None:
        self._f.close()


def read_states(path: Path) -> list[dict]:
    """Every snapshot of a states.msgpack recording (a torn last one is ignored)."""
    import msgpack

    out = []
    with open(path, "rb") as f:
        unpacker = msgpack.Unpacker(f, raw=False)
        try:
            for obj in unpacker:
                out.append(obj)
        except (msgpack.ExtraData, ValueError, msgpack.UnpackException):
            pass
    return out


def write_json_atomic(path: Path, obj) -> None:
    """Write JSON to ``path`` via a temporary file and rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2, sort_keys=False) + "\n")
    os.replace(tmp, path)


def read_records(path: Path) -> list[dict]:
    """All records of a generations.jsonl file (a torn last line is ignored)."""
    out = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return out


def merge_runs(out: Path, runs: int) -> dict:
    """Concatenate every run's records into out/generations.jsonl and summaries into out/summary.json."""
    out = Path(out)
    summaries = []
    with open(out / "generations.jsonl", "w", encoding="utf-8") as dst:
        for r in range(runs):
            d = run_dir(out, r)
            if (d / "generations.jsonl").exists():
                dst.write((d / "generations.jsonl").read_text())
            if (d / "summary.json").exists():
                summaries.append(json.loads((d / "summary.json").read_text()))
    summary = {"runs": summaries}
    write_json_atomic(out / "summary.json", summary)
    return summary
