"""`pega monitor`: attach to a running colony and show a live per-robot table, or (``--jsonl``)
print each record (and state) as one JSON line for pipes. Subscribes only."""

from __future__ import annotations

import json
import os
import sys
import threading
import time

import msgspec
from rich.console import Console


def monitor_jsonl(connect: str, colony: str, seconds: float | None, states: bool = False,
                  exit_on_end: bool = False, credentials=None, stdout=None) -> int:
    """Print every record of colony ``colony`` as it arrives, one JSON line each (the very line
    generations.jsonl gets), and with ``states`` every state (a line with ``tick``; robot rows
    as lists, as on the wire); flushed per line. The header goes to stderr."""
    from pega.services import bus
    from pega.services.listener import ColonyFeed

    stdout = stdout or sys.stdout
    t_end = time.monotonic() + seconds if seconds else float("inf")
    try:
        with bus.open_client(connect, credentials=credentials) as session:
            feed = ColonyFeed(session, colony, states=states, until_end=exit_on_end)
            try:
                print(f"monitoring colony {colony} at {connect} (JSON lines on stdout)", file=sys.stderr, flush=True)
                while (left := t_end - time.monotonic()) > 0:
                    item = feed.get(timeout=min(left, 0.5))
                    if item is None and feed.end is not None:
                        break
                    if item is not None:
                        line = json.dumps(item) if "tick" not in item else msgspec.json.encode(item).decode()
                        stdout.write(line + "\n")
                        stdout.flush()
            finally:
                feed.close()
    except KeyboardInterrupt:
        return 0
    except BrokenPipeError:  # `pega monitor --jsonl | head`: the reader left
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 0
    except Exception as exc:
        print(f"pega monitor: cannot attach to {connect}: {exc}", file=sys.stderr)
        return 1
    return 0


def monitor(connect: str, colony: str, robots: int | None, seconds: float | None, credentials=None,
            exit_on_end: bool = False) -> int:
    """Show a live table of colony ``colony`` at ``connect``; ``credentials``: the monitor's file of a
    secure colony; ``exit_on_end``: return once the colony's run ends."""
    from pega.services import bus
    from pega.services.listener import ColonyListener

    from .progress import ColonyView

    console = Console()
    holder: dict = {}
    ready, ended = threading.Event(), threading.Event()
    lock = threading.Lock()

    def view_for(n: int) -> ColonyView:  # from the callbacks' threads and this one
        with lock:
            if "view" not in holder:
                holder["view"] = ColonyView(n, 0, 1, title=f"colony {colony}", width=console.width)
                ready.set()
            return holder["view"]

    def on_state(snap: dict) -> None:
        view_for(robots or len(snap["robots"])).on_state(snap)

    def on_status(rec) -> None:
        if robots or "view" in holder:
            view_for(robots or 1).on_record(rec)

    try:
        with bus.open_client(connect, credentials=credentials) as session, \
                ColonyListener(session, colony, on_state=on_state, on_status=on_status,
                               on_end=(lambda _end: ended.set()) if exit_on_end else None):
            console.print(f"monitoring colony [bold]{colony}[/] at {connect} (Ctrl-C to stop)")
            if robots:
                view_for(robots)
            t_end = time.monotonic() + seconds if seconds else float("inf")
            while not ready.wait(0.2):
                if time.monotonic() > t_end:
                    console.print("no colony state seen")
                    return 1
            view = holder["view"]
            with view.live(console):
                while time.monotonic() < t_end and not ended.wait(0.25):
                    pass
    except KeyboardInterrupt:
        return 0
    except Exception as exc:
        console.print(f"pega monitor: cannot attach to {connect}: {exc}")
        return 1
    return 0
