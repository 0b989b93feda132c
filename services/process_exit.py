"""How the pega processes (the CLI, the world and robot nodes) end once their work is done.

zenoh-python runs native threads that call into Python. If one of them is still on its way into
or out of the interpreter while CPython finalizes (the threads are stopped with a forced unwind
that a native frame catches), the process aborts with "FATAL: exception not rethrown" (exit
-6) after everything it had to do was done: seen once in a full test run, on the launcher of
an interrupted colony. So a process that loaded Zenoh ends with ``os._exit`` after flushing its
output and logs; every file a command writes is closed by then (schemas.atomic). A process
without Zenoh exits normally.
"""

from __future__ import annotations

import logging
import os
import sys


def exit_process(code: int | None) -> None:
    """End this process with exit status ``code`` (None: 0), as ``sys.exit`` would, skipping the
    interpreter's finalization if Zenoh was loaded."""
    status = 0 if code is None else int(code)
    if "zenoh" not in sys.modules:
        sys.exit(status)
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(status)
