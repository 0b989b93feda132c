"""A recorded run for replay and export (no pygame): its state maps and generation records.
Frame ``i`` is ``states[i]`` with the records whose ``t_sim <= states[i]["t_sim"]``."""

from __future__ import annotations

import bisect
from pathlib import Path

from pega.services import wire

from .model import ColonyStats


class RecordingError(ValueError):
    """A directory without a usable recording; the message says what is missing."""


class Recording:
    """A recorded run: its state maps (robots as ``wire.RobotRow``) and its generation records."""

    def __init__(self, states: list[dict], records: list[dict], source: str = ""):
        if not states:
            raise RecordingError(f"{source or 'recording'} holds no states")
        try:
            self.states = [wire.with_robot_rows(s) for s in states]
        except wire.BadMessage as exc:
            raise RecordingError(f"{source or 'recording'} holds a malformed state ({exc})") from None
        self.times = [float(s.get("t_sim", 0.0)) for s in self.states]
        self.records = sorted(records, key=lambda r: float(r.get("t_sim") or 0.0))
        self.record_times = [float(r.get("t_sim") or 0.0) for r in self.records]
        self.source = source
        self._stats = ColonyStats()
        self._applied = 0

    @classmethod
    def load(cls, directory: Path, run: int = 0) -> "Recording":
        from pega.schemas.rundir import read_records
        from pega.services.records import read_states, run_dir

        directory = Path(directory)
        if not directory.is_dir():
            raise RecordingError(f"{directory} is not a directory")
        candidates = [run_dir(directory, run), directory]
        for d in candidates:
            if (d / "states.msgpack").exists():
                break
        else:
            raise RecordingError(f"no recording of run {run} in {directory} "
                                 f"(expected {run_dir(directory, run) / 'states.msgpack'}; record with `pega run --record K`)")
        states = read_states(d / "states.msgpack")
        rec_path = d / "generations.jsonl"
        if rec_path.exists():
            records = read_records(rec_path)
        elif (directory / "generations.jsonl").exists():
            records = [r for r in read_records(directory / "generations.jsonl") if r.get("run", 0) == run]
        else:
            records = []
        states = [s for s in states if int(s.get("run", run)) == run] or states
        return cls(states, records, str(d))

    def __len__(self) -> int:
        return len(self.states)

    @property
    def t_start(self) -> float:
        return self.times[0]

    @property
    def t_end(self) -> float:
        return self.times[-1]

    def index_at(self, t: float) -> int:
        """The last frame with t_sim <= t (the first frame if t is before it)."""
        return max(0, bisect.bisect_right(self.times, t) - 1)

    def frames(self, t_from: float | None = None, t_to: float | None = None,
               step_s: float | None = None) -> list[int]:
        """Frame indices in [t_from, t_to]: every frame, or one per ``step_s`` simulated seconds."""
        lo = self.t_start if t_from is None else t_from
        hi = self.t_end if t_to is None else t_to
        if step_s is None:
            return [i for i, t in enumerate(self.times) if lo - 1e-9 <= t <= hi + 1e-9]
        out, k = [], 0
        while lo + k * step_s <= hi + 1e-9:
            out.append(self.index_at(lo + k * step_s))
            k += 1
        return out

    def stats_at(self, i: int) -> ColonyStats:
        """Panel statistics of frame i: the records with t_sim <= the frame's t_sim."""
        n = bisect.bisect_right(self.record_times, self.times[i] + 1e-9)
        if n < self._applied:
            self._stats, self._applied = ColonyStats(), 0
        for rec in self.records[self._applied:n]:
            self._stats.add(rec)
        self._applied = n
        return self._stats
