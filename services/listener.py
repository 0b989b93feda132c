"""One listener for a colony's world/state, robot/*/status and world/end keys, used by every
program that watches a colony without taking part in it (the launcher's progress view, `pega
monitor`, `pega view`). It only subscribes; it never publishes.

The callbacks run on Zenoh's network thread, in the order the samples arrive (so a listener that
stops on world/end has had every record sent before it; ``ordered``), concurrently with the owner's
thread: what they touch needs a lock (or, like ``collections.deque.append``, must be thread-safe),
and they must be short (a callback holds up that session's further samples). A
payload that does not decode is dropped and counted in ``dropped`` by its ``BadMessage`` kind.
``close()`` undeclares the subscribers; the session stays the caller's to close (Zenoh may hang
at exit while a session with a Python callback subscriber is still open).
"""

from __future__ import annotations

import collections
import queue
import threading
from typing import Callable

from . import keys, wire

Callback = Callable[[object], None]


class ColonyListener:
    """Subscribe ``session`` to colony ``colony``: ``on_state`` gets each state map (robots as
    ``wire.RobotRow``), ``on_status`` each generation record (``GenerationRecord``; bits of
    ``n_bits`` when given), ``on_end`` each end map; a callback left None is not subscribed.

    ``raw``: hand the callbacks the payload bytes undecoded, for a consumer that keeps only the
    newest and decodes it on its own thread (the arena view, with the same ``wire`` decoders).
    ``ordered`` (default): Zenoh's network thread calls the callbacks, in the order the samples
    arrive; False: zenoh-python's default, a Python thread per subscriber (no order between the
    keys), for a session whose network threads must never wait for this process's GIL (a router
    that carries a colony's traffic).
    """

    def __init__(self, session, colony: str, *, on_state: Callback | None = None,
                 on_status: Callback | None = None, on_end: Callback | None = None,
                 n_bits: int | None = None, raw: bool = False, ordered: bool = True):
        self.n_bits = n_bits
        self.dropped: collections.Counter = collections.Counter()
        self._lock = threading.Lock()
        import zenoh  # here: importing this module (the launcher does) must not load Zenoh (tests/test_cells.py)

        wanted = ((keys.state(colony), "state", on_state), (keys.all_status(colony), "status", on_status),
                  (keys.end(colony), "end", on_end))
        # ordered: direct callbacks. With a Python thread per subscriber, world/end could overtake
        # the last records, which arrive before it (tests/test_listener.py).
        self._subs = [session.declare_subscriber(key, zenoh.handlers.Callback(self._handler(kind, callback, raw),
                                                                               indirect=not ordered))
                      for key, kind, callback in wanted if callback is not None]

    def decode(self, kind: str, raw: bytes):
        """Payload ``raw`` of a ``kind`` key ("state", "status" or "end") decoded; raises wire.BadMessage."""
        if kind == "state":
            return wire.decode_state(raw)
        if kind == "status":
            return wire.decode_status(raw, self.n_bits)
        return wire.decode_end(raw)

    def _handler(self, kind: str, callback: Callback, raw: bool):
        if raw:
            return lambda sample: callback(sample.payload.to_bytes())

        def on_sample(sample):
            try:
                value = self.decode(kind, sample.payload.to_bytes())
            except wire.BadMessage as exc:
                with self._lock:
                    self.dropped[exc.kind] += 1
                return
            callback(value)

        return on_sample

    def close(self) -> None:
        """Undeclare the subscribers (a second call does nothing)."""
        with self._lock:
            subs, self._subs = self._subs, []
        for sub in subs:
            sub.undeclare()

    def __enter__(self) -> "ColonyListener":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class ColonyFeed:
    """A colony's live records (and states) in arrival order, for a loop on the owner's thread.

    The listener's callbacks only put into a ``queue.Queue``; iterating yields each record as a
    dict in the field order of generations.jsonl and, with ``states``, each state map (it has a
    ``tick``, a record never does), and stops after ``world/end`` (``until_end``) or ``close()``.
    The session stays the caller's to close, after this feed's ``close()``.
    """

    _END, _CLOSED = object(), object()

    def __init__(self, session, colony: str, *, states: bool = False, until_end: bool = True,
                 n_bits: int | None = None):
        self._queue: queue.Queue = queue.Queue()
        self.end: dict | None = None
        put = self._queue.put
        self._listener = ColonyListener(
            session, colony, n_bits=n_bits, on_status=lambda rec: put(wire.record_to_dict(rec)),
            on_state=put if states else None, on_end=(lambda end: put((self._END, end))) if until_end else None)

    def get(self, timeout: float | None = None):
        """The next record or state; None when the run ended, the feed is closed or ``timeout`` passed."""
        try:
            item = self._queue.get(timeout=timeout)
        except queue.Empty:
            return None
        if item is self._CLOSED:
            self._queue.put(item)  # every later get() sees it too
            return None
        if isinstance(item, tuple) and item[0] is self._END:
            self.end = item[1]
            self._queue.put(self._CLOSED)
            return None
        return item

    def __iter__(self):
        while (item := self.get()) is not None:
            yield item

    def close(self) -> None:
        """Unsubscribe, and end any iteration (also one blocked on another thread)."""
        self._listener.close()
        self._queue.put(self._CLOSED)
