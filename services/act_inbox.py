"""A world's inbox of acts: Zenoh's own FIFO channel, read by the world thread, with wake-ups.

A subscriber with a Python callback has zenoh-python's thread take the GIL for every sample and
then wake the world thread, a second hand-over per act. Here the samples wait in the
subscriber's channel (``zenoh.handlers.FifoChannel``, Rust) and the world thread takes them
itself: ``recv`` blocks without holding the GIL. Zenoh's channel has no timeout, and two things
must end a wait early: a membership change and the wait's deadline. Both put an empty sample on
a wake key that the subscription matches, delivered within this session only
(``Locality.SESSION_LOCAL``: it never reaches the network, so no router, ACL or other
subscriber sees it). A small thread watches the deadline.
"""

from __future__ import annotations

import threading
import time
import weakref

import zenoh

#: How often the deadline thread looks at the waiting thread's deadline (s): a ``get`` ends at
#: most this much after its timeout.
DEADLINE_POLL_S = 0.02


class ActInbox:
    """Samples of ``key_expr`` in arrival order, for one reading thread.

    ``wake_key`` must match ``key_expr`` and name no real sender; ``capacity`` samples can wait
    (Zenoh's receiving thread blocks when they are more, so give room for a tick's acts plus one
    wake-up per membership change)."""

    def __init__(self, session: zenoh.Session, key_expr: str, wake_key: str, capacity: int,
                 poll_s: float = DEADLINE_POLL_S):
        self.wake_key = wake_key
        self._waker = session.declare_publisher(wake_key, allowed_destination=zenoh.Locality.SESSION_LOCAL)
        self._sub = session.declare_subscriber(key_expr, zenoh.handlers.FifoChannel(capacity))
        self._deadline: float | None = None
        self._closing = threading.Event()
        # the thread holds the inbox weakly: an inbox dropped without close() ends it too
        self._watch = threading.Thread(target=_watch_deadline, args=(weakref.ref(self), self._closing, poll_s),
                                       name="pega-inbox-deadline", daemon=True)
        self._watch.start()

    def get(self, timeout_s: float) -> tuple[str, zenoh.Sample] | None:
        """The next sample with its key (read once here, so the caller need not again), waiting at
        most ``timeout_s`` (plus up to ``poll_s``); None if woken first, by ``wake`` or the deadline."""
        self._deadline = time.monotonic() + timeout_s
        try:
            sample = self._sub.recv()
        finally:
            self._deadline = None
        key = str(sample.key_expr)
        return None if key == self.wake_key else (key, sample)

    def get_nowait(self) -> tuple[str, zenoh.Sample] | None:
        """The next sample already in, with its key (wake-ups skipped), or None."""
        while (sample := self._sub.try_recv()) is not None:
            if (key := str(sample.key_expr)) != self.wake_key:
                return key, sample
        return None

    def wake(self) -> None:
        """End the current ``get`` now, from any thread (with nobody waiting, the next ``get``
        ends at once: its caller checks again what it waits for). After ``close``, nothing."""
        try:
            self._waker.put(b"")
        except zenoh.ZError:  # closed (a liveliness callback may still be on its way)
            pass

    def close(self) -> None:
        """Stop the deadline thread and undeclare (the session stays open)."""
        self._closing.set()
        self._watch.join()
        self._sub.undeclare()
        self._waker.undeclare()


def _watch_deadline(ref: weakref.ref, closing: threading.Event, poll_s: float) -> None:
    """Wake the inbox's reader once its deadline has passed; ends when the inbox is closed or gone."""
    while not closing.wait(poll_s):
        inbox = ref()
        if inbox is None:
            return
        deadline = inbox._deadline
        if deadline is not None and time.monotonic() >= deadline:
            inbox._deadline = None
            inbox.wake()
        del inbox
