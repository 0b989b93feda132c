"""Every message schema on the bus, in one place: msgpack maps with short keys.

Decoders validate fully and raise ``BadMessage(kind)`` with a short kind name for counting;
the world and the robots drop such messages and count them, never crash on them.
docs/protocol.md documents each schema.
"""

from __future__ import annotations

import math
from dataclasses import asdict

import msgpack
import msgspec

from pega_core.interface import Action, Command, GenerationRecord, Phase, Sense

MAX_FRAME = 255
MAX_FRAMES = 16
ACTIONS = frozenset(int(a) for a in Action)
PHASES = frozenset(int(p) for p in Phase)
EVENTS = frozenset(("crossover", "best_bit", "mutation", "none", "random", "transfer"))


class BadMessage(ValueError):
    """A message that failed to decode or validate; ``kind`` names the failure for counting."""

    def __init__(self, kind: str, detail: str = ""):
        super().__init__(f"{kind}: {detail}" if detail else kind)
        self.kind, self.detail = kind, detail


def _unpack(raw: bytes) -> dict:
    try:
        obj = msgpack.unpackb(raw, raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several types
        raise BadMessage("not_msgpack", str(exc)[:80]) from None
    if not isinstance(obj, dict):
        raise BadMessage("not_a_map")
    return obj


def _field(obj: dict, key: str, types, kind: str = "bad_field"):
    value = obj.get(key)
    if type(value) not in (types if isinstance(types, tuple) else (types,)):
        raise BadMessage(kind, f"{key}={value!r}")
    return value


def _pack(obj: dict) -> bytes:
    return msgpack.packb(obj, use_bin_type=True)


# -- sense: world -> robot ---------------------------------------------------------------------
def encode_sense(s: Sense, checkpoint: bool = False) -> bytes:
    """{t: tick, ir: [l, r], li: quadrant 0-3, bu: bumper, be: [l, r], rx: [bytes...], tb: tx busy,
    ck: true only on a checkpoint tick (the robot saves its state before stepping; absent = false)}."""
    obj = {"t": s.tick, "ir": [s.ir_left, s.ir_right], "li": s.light, "bu": s.bumper,
           "be": [s.beacon_left, s.beacon_right], "rx": list(s.rx), "tb": s.tx_busy}
    if checkpoint:
        obj["ck"] = True
    return _pack(obj)


def _bool_pair(obj: dict, key: str) -> tuple[bool, bool]:
    v = obj.get(key)
    if type(v) is not list or len(v) != 2 or any(type(x) is not bool for x in v):
        raise BadMessage("bad_field", f"{key}={v!r}")
    return v[0], v[1]


def decode_sense(raw: bytes) -> Sense:
    return decode_sense_flagged(raw)[0]


def decode_sense_flagged(raw: bytes) -> tuple[Sense, bool]:
    """(sense, is this a checkpoint tick?)."""
    obj = _unpack(raw)
    checkpoint = obj.get("ck", False)
    if type(checkpoint) is not bool:
        raise BadMessage("bad_field", f"ck={checkpoint!r}")
    tick = _field(obj, "t", int)
    ir, be = _bool_pair(obj, "ir"), _bool_pair(obj, "be")
    light = _field(obj, "li", int)
    if not 0 <= light <= 3:
        raise BadMessage("bad_field", f"li={light}")
    rx = _field(obj, "rx", list)
    if len(rx) > MAX_FRAMES or any(type(f) is not bytes or len(f) > MAX_FRAME for f in rx):
        raise BadMessage("bad_field", "rx")
    return Sense(tick, ir[0], ir[1], light, _field(obj, "bu", bool), be[0], be[1], tuple(rx),
                 _field(obj, "tb", bool)), checkpoint


# -- act: robot -> world -----------------------------------------------------------------------
def encode_act(robot: int, tick: int, cmd: Command, record: GenerationRecord | None) -> bytes:
    """{r: robot, t: tick, a: action 0-3, b: beacon, x: frame bytes or nil, p: phase, s: status or nil}."""
    return _pack({"r": robot, "t": tick, "a": cmd.action, "b": cmd.beacon, "x": cmd.tx,
                  "p": cmd.phase, "s": record_to_dict(record) if record else None})


def decode_act(raw: bytes, n_bits: int) -> tuple[int, int, Command, GenerationRecord | None]:
    """(robot, tick, command, record or None); validates everything, including the record."""
    obj = _unpack(raw)
    robot, tick = _field(obj, "r", int), _field(obj, "t", int)
    action, phase = _field(obj, "a", int), _field(obj, "p", int)
    if action not in ACTIONS or phase not in PHASES:
        raise BadMessage("bad_field", f"a={action} p={phase}")
    tx = obj.get("x")
    if tx is not None and (type(tx) is not bytes or not 0 < len(tx) <= MAX_FRAME):
        raise BadMessage("bad_field", "x")
    status = obj.get("s")
    record = None if status is None else decode_record_dict(status, n_bits, robot)
    return robot, tick, Command(action, _field(obj, "b", bool), tx, phase), record


# -- status: robot -> anyone; also carried inside act ------------------------------------------
RECORD_FIELDS = ("run", "robot", "pid", "generation", "t_sim", "fitness", "best_fitness", "bits",
                 "best_bits", "partner", "event", "seek_s", "retransmits", "frames_bad")


def record_to_dict(r: GenerationRecord) -> dict:
    """The generation record as a plain dict, in the field order of generations.jsonl."""
    d = asdict(r)
    return {k: d[k] for k in RECORD_FIELDS}


def encode_status(r: GenerationRecord) -> bytes:
    return _pack(record_to_dict(r))


def _fitness(value, key: str) -> float:
    if type(value) not in (int, float) or not math.isfinite(value) or not 0.0 <= value <= 100.0:
        raise BadMessage("bad_fitness", f"{key}={value!r}")
    return float(value)


def _bits(value, n_bits: int, key: str) -> str:
    if type(value) is not str or len(value) != n_bits or set(value) - {"0", "1"}:
        raise BadMessage("bad_bits", f"{key}={value!r}")
    return value


def _count(d: dict, key: str) -> int:
    value = d.get(key)
    if type(value) is not int or value < 0:
        raise BadMessage("bad_status", f"{key}={value!r}")
    return value


def decode_record_dict(d, n_bits: int, robot: int | None = None) -> GenerationRecord:
    """Validate a status map: bits of the layout's length, finite fitness in 0-100, known event."""
    if not isinstance(d, dict):
        raise BadMessage("bad_status")
    rid = _field(d, "robot", int, "bad_status")
    if robot is not None and rid != robot:
        raise BadMessage("wrong_robot", f"status of {rid} from {robot}")
    event = _field(d, "event", str, "bad_status")
    if event not in EVENTS:
        raise BadMessage("bad_status", f"event={event!r}")
    partner = d.get("partner")
    if partner is not None and type(partner) is not int:
        raise BadMessage("bad_status", "partner")
    seek = d.get("seek_s")
    if seek is not None and (type(seek) not in (int, float) or not math.isfinite(seek)):
        raise BadMessage("bad_status", "seek_s")
    t_sim = d.get("t_sim")
    if type(t_sim) not in (int, float) or not math.isfinite(t_sim):
        raise BadMessage("bad_status", "t_sim")
    return GenerationRecord(
        robot=rid, generation=_field(d, "generation", int, "bad_status"), t_sim=float(t_sim),
        fitness=_fitness(d.get("fitness"), "fitness"),
        best_fitness=_fitness(d.get("best_fitness"), "best_fitness"),
        bits=_bits(d.get("bits"), n_bits, "bits"), best_bits=_bits(d.get("best_bits"), n_bits, "best_bits"),
        partner=partner, event=event, seek_s=None if seek is None else float(seek),
        retransmits=_count(d, "retransmits"), frames_bad=_count(d, "frames_bad"),
        pid=_field(d, "pid", int, "bad_status"), run=_field(d, "run", int, "bad_status"),
    )


def decode_status(raw: bytes, n_bits: int | None = None) -> GenerationRecord:
    """A validated status record; ``n_bits`` None (a listener that does not know the task's
    layout) takes the length of the record's own ``bits``, which ``best_bits`` must share."""
    d = _unpack(raw)
    if n_bits is None:
        bits = d.get("bits")
        if type(bits) is not str or not bits:
            raise BadMessage("bad_bits", f"bits={bits!r}")
        n_bits = len(bits)
    return decode_record_dict(d, n_bits)


# -- world state and end -----------------------------------------------------------------------
class RobotRow(msgspec.Struct, array_like=True, frozen=True):
    """One robot of a state map. On the wire (and in states.msgpack) it stays the list
    ``[id, x, y, heading, phase, alive, ir_left, ir_right, beacon]``; decoded, its fields have names.
    A shorter row (an older recording) takes the defaults of the fields it lacks."""

    id: int
    x: float
    y: float
    heading: float
    phase: int = 0
    alive: bool = True
    ir_left: bool = False
    ir_right: bool = False
    beacon: bool = False


def encode_state(snapshot: dict) -> bytes:
    """{tick, t_sim, tps, run, robots: [[id, x, y, heading, phase, alive, ir_left, ir_right, beacon]...],
    light: [x, y], links: [[src, dst]...], arena: {...}, dead: [ids], done: [ids], counters: {...}}."""
    return _pack(snapshot)


def with_robot_rows(state: dict) -> dict:
    """A state map (decoded from the bus, recorded in states.msgpack, or a world snapshot) whose
    robots are ``RobotRow``s: ``state`` itself when they are already, else a shallow copy."""
    if not isinstance(state, dict):
        raise BadMessage("not_a_map")
    rows = _field(state, "robots", list)
    if all(type(r) is RobotRow for r in rows):
        return state
    try:
        return {**state, "robots": msgspec.convert(rows, list[RobotRow])}
    except msgspec.ValidationError as exc:
        raise BadMessage("bad_field", f"robots: {exc}") from None


def decode_state(raw: bytes) -> dict:
    """A state map with its robots as ``RobotRow``s."""
    obj = _unpack(raw)
    _field(obj, "tick", int)
    return with_robot_rows(obj)


def encode_end(run: int, reason: str) -> bytes:
    """{run, reason}: the world finished (or aborted) run ``run``; robot processes exit."""
    return _pack({"run": run, "reason": reason})


def decode_end(raw: bytes) -> dict:
    obj = _unpack(raw)
    _field(obj, "run", int)
    return obj


# -- config: launcher -> remote robot hosts (query reply) ---------------------------------------
def encode_config(toml_text: str, run: int | None, finished: bool) -> bytes:
    """{toml: the colony config, run: the run now starting or going on (nil: none yet), finished}."""
    return _pack({"toml": toml_text, "run": run, "finished": finished})


def decode_config(raw: bytes) -> dict:
    obj = _unpack(raw)
    _field(obj, "toml", str)
    if obj.get("run") is not None:
        _field(obj, "run", int)
    _field(obj, "finished", bool)
    return obj
