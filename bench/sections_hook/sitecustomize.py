"""bench/loop_sections.py's probe: where a colony loop's thread spends its wall and CPU time.

Loaded by every Python process whose PYTHONPATH starts with this folder; it acts only if
PEGA_SECTIONS_DIR is set. Once pega's world and transports are imported it wraps
``run_colony`` (the whole loop), ``World.senses``, ``World.step`` and both transports'
``exchange`` (and the Zenoh transport's ``_drain``, inside ``exchange``) with
``time.perf_counter`` and ``time.thread_time`` (the calling thread's CPU, kernel included).
At exit (also ``os._exit``, which the Zenoh processes use) a process that ran the loop writes
``<PEGA_SECTIONS_DIR>/sections-<pid>.json``: {section: [calls, wall s, CPU s]}, and a robot
process forked by services/robot_forks.py writes ``robot-<pid>.json``: {"cpu_s": its own CPU,
all threads}. Nothing else changes: the wrapped methods are called with their arguments and
return their results.
"""

import atexit
import builtins
import json
import os
import sys
import time

_DIR = os.environ.get("PEGA_SECTIONS_DIR")
_acc: dict[str, list] = {}
_TARGETS = (("pega.services.colony", None, "run_colony"), ("pega.world.sim", "World", "senses"),
            ("pega.world.sim", "World", "step"), ("pega.services.zenoh_transport", "ZenohTransport", "exchange"),
            ("pega.services.zenoh_transport", "ZenohTransport", "_drain"),
            ("pega.services.inproc", "InprocTransport", "exchange"))
_done: set = set()
_PID0 = os.getpid()  # a robot is a fork of the fork server that loaded this module
try:
    _ROBOT_FORKS = "pega.services.robot_forks" in open("/proc/self/cmdline").read()
except OSError:
    _ROBOT_FORKS = False


def _wrapped(f, key: str):
    pc, tt = time.perf_counter, time.thread_time
    _acc[key] = [0, 0.0, 0.0]

    def timed(*a, **k):
        w0, c0 = pc(), tt()
        try:
            return f(*a, **k)
        finally:
            r = _acc[key]
            r[0] += 1
            r[1] += pc() - w0
            r[2] += tt() - c0
    return timed


def _patch() -> None:
    for mod, cls, name in _TARGETS:
        if (mod, cls, name) in _done:
            continue
        m = sys.modules.get(mod)
        owner = getattr(m, cls, None) if cls else m
        if owner is None or not hasattr(owner, name):
            continue  # not imported (or not finished importing) yet
        _done.add((mod, cls, name))
        setattr(owner, name, _wrapped(getattr(owner, name), f"{cls or mod.rsplit('.', 1)[-1]}.{name}"))


def _write() -> None:
    if _ROBOT_FORKS and os.getpid() != _PID0:
        with open(os.path.join(_DIR, f"robot-{os.getpid()}.json"), "w") as f:
            json.dump({"cpu_s": round(time.process_time(), 6)}, f)
    if _acc.get("colony.run_colony", [0])[0]:
        with open(os.path.join(_DIR, f"sections-{os.getpid()}.json"), "w") as f:
            json.dump({k: [n, round(w, 6), round(c, 6)] for k, (n, w, c) in _acc.items()}, f)


if _DIR:
    _import = builtins.__import__

    def _importing(name, *a, **k):
        m = _import(name, *a, **k)
        if len(_done) < len(_TARGETS):
            _patch()
        return m

    builtins.__import__ = _importing
    atexit.register(_write)
    _exit = os._exit

    def _os_exit(code):
        _write()
        _exit(code)

    os._exit = _os_exit
