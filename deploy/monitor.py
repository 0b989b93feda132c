"""`pega monitor`: attach to a running colony and show a live per-robot table. Subscribes only."""

from __future__ import annotations

import threading
import time

from rich.console import Console


def monitor(connect: str, colony: str, robots: int | None, seconds: float | None, credentials=None) -> int:
    """Show a live table of colony ``colony`` at ``connect``; ``credentials``: the monitor's file of a secure colony."""
    from pega.services import bus
    from pega.services.listener import ColonyListener

    from .progress import ColonyView

    console = Console()
    holder: dict = {}
    ready = threading.Event()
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
                ColonyListener(session, colony, on_state=on_state, on_status=on_status):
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
                while time.monotonic() < t_end:
                    time.sleep(0.25)
    except KeyboardInterrupt:
        return 0
    except Exception as exc:
        console.print(f"pega monitor: cannot attach to {connect}: {exc}")
        return 1
    return 0
