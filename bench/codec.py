"""Per-message cost of the bus codec: msgspec schemas (services.wire) against the hand-written
msgpack decoding with Python checks that they replaced (kept here, verbatim in spirit, as the
reference). One process, no bus: only decode/encode of the messages the world handles per tick.

    .venv/bin/python bench/codec.py            (also: bench/ticks.py --codec)
"""

from __future__ import annotations

import math
import platform
import sys
import timeit
from pathlib import Path

import msgpack

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from pega.core.interface import Command, GenerationRecord, Sense  # noqa: E402
from pega.services import wire  # noqa: E402


def _old_decode_act(raw: bytes, n_bits: int):
    """The pre-msgspec decoder of an act: msgpack.unpackb, then one Python check per field."""
    obj = msgpack.unpackb(raw, raw=False, strict_map_key=True)
    if not isinstance(obj, dict):
        raise ValueError("not_a_map")
    robot, tick, action, phase = obj.get("r"), obj.get("t"), obj.get("a"), obj.get("p")
    if any(type(v) is not int for v in (robot, tick, action, phase)) or action not in (0, 1, 2, 3) \
            or phase not in (0, 1, 2, 3):
        raise ValueError("bad_field")
    tx = obj.get("x")
    if tx is not None and (type(tx) is not bytes or not 0 < len(tx) <= 255):
        raise ValueError("bad_field")
    if type(obj.get("b")) is not bool:
        raise ValueError("bad_field")
    s, record = obj.get("s"), None
    if s is not None:
        for k in ("fitness", "best_fitness"):
            v = s.get(k)
            if type(v) not in (int, float) or not math.isfinite(v) or not 0 <= v <= 100:
                raise ValueError("bad_fitness")
        for k in ("bits", "best_bits"):
            v = s.get(k)
            if type(v) is not str or len(v) != n_bits or set(v) - {"0", "1"}:
                raise ValueError("bad_bits")
        record = GenerationRecord(s["robot"], s["generation"], float(s["t_sim"]), float(s["fitness"]),
                                  float(s["best_fitness"]), s["bits"], s["best_bits"], s["partner"], s["event"],
                                  s["seek_s"], s["retransmits"], s["frames_bad"], s["pid"], s["run"])
    return robot, tick, Command(action, obj["b"], tx, phase), record


def _old_encode_sense(s: Sense) -> bytes:
    return msgpack.packb({"t": s.tick, "ir": [s.ir_left, s.ir_right], "li": s.light, "bu": s.bumper,
                          "be": [s.beacon_left, s.beacon_right], "rx": list(s.rx), "tb": s.tx_busy},
                         use_bin_type=True)


def measure(number: int = 50_000) -> list[tuple[str, float, float]]:
    """(message, µs hand-written, µs msgspec) for the world's per-tick work."""
    sense = Sense(1234, True, False, 2, False, False, True, (b"\x01\x02\x03\x04\x05\x06",), False)
    rec = GenerationRecord(0, 5, 123.4, 55.5, 70.0, "01101100", "01101111", 1, "crossover", 3.2, 1, 0, 4242, 0)
    act = wire.encode_act(0, 1234, Command(1, True, b"\x07" * 9, 1), None)
    act_rec = wire.encode_act(0, 1234, Command(1, True, None, 1), rec)
    rows = []
    for name, old, new in [
        ("decode act", lambda: _old_decode_act(act, 8), lambda: wire.decode_act(act, 8)),
        ("decode act + record", lambda: _old_decode_act(act_rec, 8), lambda: wire.decode_act(act_rec, 8)),
        ("encode sense", lambda: _old_encode_sense(sense), lambda: wire.encode_sense(sense)),
    ]:
        assert old()[:3] == new()[:3] if name.startswith("decode") else old() == new(), name
        t_old = min(timeit.repeat(old, number=number, repeat=3)) / number * 1e6
        t_new = min(timeit.repeat(new, number=number, repeat=3)) / number * 1e6
        rows.append((name, t_old, t_new))
    return rows


def render(rows) -> str:
    lines = [f"codec, per message ({platform.node()}, {platform.python_version()}); µs hand-written / msgspec",
             f"{'message':22} {'hand':>8} {'msgspec':>8} {'speed-up':>9}"]
    lines += [f"{n:22} {a:8.2f} {b:8.2f} {a / b:8.1f}x" for n, a, b in rows]
    return "\n".join(lines)


if __name__ == "__main__":
    print(render(measure()))
