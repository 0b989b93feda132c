"""Where the colony loop's tick goes, over Zenoh and inproc: wall and CPU per tick by section.

    .venv/bin/python bench/loop_sections.py [--robots 2,8] [--generations 20] [--transports zenoh,inproc] [--json FILE]

Runs `pega run --robots N --transport T --generations G --seed 1 --quiet` (bench/commands.py: the
CLI entry point, default settings) for T = zenoh and inproc, with the probe of
bench/sections_hook/ loaded into every process (PYTHONPATH). The process that runs the colony
loop (the world process over Zenoh, the launcher inproc) reports, for ``World.senses``,
``World.step``, the transport's ``exchange`` (over Zenoh also its ``_drain``: taking and checking
the acts) and the whole ``run_colony``, the calls, the wall time and the loop thread's own CPU
(``time.thread_time``); over Zenoh also each robot process's CPU (all its threads, start-up
included), per tick of the run. Per tick: µs of wall and of CPU; "loop, rest" is ``run_colony`` less
the three. Over Zenoh, ``exchange``'s wall less its CPU is the time the world thread waits for
the robots' acts. The probe's own cost (two clock reads per call) is in every figure. Beside
each Zenoh row, right after it, the bare bus of the same N: bench/lean_echo.py's lockstep echo
(ticks/s and its round trip in µs), as bench/ticks.py measures it.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script: make the bench package importable
    sys.path.insert(0, str(ROOT))

from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from bench.commands import pega_run  # noqa: E402
from bench.lean_echo import lean_echo  # noqa: E402

HOOK = ROOT / "bench" / "sections_hook"
ECHO_S, ECHO_WARM_S = 3.0, 1.0  # the echo's timed and warm-up seconds (bench/ticks.py's full lengths)
SECTIONS = (("World.senses", "world: senses"), ("World.step", "world: step"),
            ("ZenohTransport.exchange", "exchange (zenoh)"), ("ZenohTransport._drain", "  of which _drain"),
            ("InprocTransport.exchange", "exchange (inproc: brains)"))


def measure(n: int, transport: str, generations: int) -> dict:
    """One probed `pega run`: per-tick µs (wall, CPU) by section, ticks, ticks/s, error."""
    with tempfile.TemporaryDirectory(prefix="pega-bench-sections-") as d:
        env = {"PEGA_SECTIONS_DIR": d, "PYTHONPATH": os.pathsep.join(filter(None, [str(HOOK), os.environ.get("PYTHONPATH")]))}
        res = pega_run(n, transport, generations, env=env)
        files = sorted(Path(d).glob("sections-*.json"))
        sec = json.loads(files[0].read_text()) if files else {}
        robots_cpu = [json.loads(f.read_text())["cpu_s"] for f in Path(d).glob("robot-*.json")]
    ticks = res.run.get("ticks", 0)
    out = {"robots": n, "transport": transport, "ticks": ticks, "ticks_per_s": res.run.get("ticks_per_s"),
           "error": res.error or (None if sec else "no process reported its loop"), "us_per_tick": {},
           "calls": {k: v[0] for k, v in sec.items()}}
    if transport == "zenoh":
        echo = lean_echo(n, ECHO_S, ECHO_WARM_S)
        out["echo_ticks_per_s"], out["echo_error"] = echo.ticks_per_s, echo.error
    if not ticks or not sec:
        return out
    per = out["us_per_tick"]
    for key, (_, wall, cpu) in sec.items():
        per[key] = [round(1e6 * wall / ticks, 1), round(1e6 * cpu / ticks, 1)]
    if robots_cpu:
        out["robot_processes"] = len(robots_cpu)
        out["robot_cpu_us_per_tick"] = round(1e6 * sum(robots_cpu) / len(robots_cpu) / ticks, 1)
    loop = per.get("colony.run_colony", [0, 0])
    parts = [per.get(k, [0, 0]) for k in ("World.senses", "World.step", "ZenohTransport.exchange", "InprocTransport.exchange")]
    per["loop, rest"] = [round(loop[i] - sum(p[i] for p in parts), 1) for i in (0, 1)]
    return out


def render(console: Console, rows: list[dict]) -> None:
    t = Table(title="µs per tick of the colony loop's thread: wall / CPU (pega run, phototaxis, seed 1)")
    t.add_column("section")
    for r in rows:
        t.add_column(f"N={r['robots']} {r['transport']}", justify="right")
    names = [*SECTIONS, ("loop, rest", "loop, rest"), ("colony.run_colony", "whole tick")]
    for key, label in names:
        cells = []
        for r in rows:
            v = r["us_per_tick"].get(key)
            cells.append(f"{v[0]:.0f} / {v[1]:.0f}" if v else "")
        if any(cells):
            t.add_row(label, *cells)
    if any(r.get("robot_cpu_us_per_tick") for r in rows):
        t.add_row("each robot process, CPU", *[f"{r['robot_cpu_us_per_tick']:.0f}" if r.get("robot_cpu_us_per_tick")
                                                 else "" for r in rows])
    t.add_row("ticks/s", *[f"{r['ticks_per_s'] or 0:,.0f}" for r in rows])
    if any(r.get("echo_ticks_per_s") for r in rows):
        t.add_row("bare echo, same N: ticks/s (round trip µs)",
                  *[f"{r['echo_ticks_per_s']:,.0f} ({1e6 / r['echo_ticks_per_s']:.0f})" if r.get("echo_ticks_per_s")
                    else "" for r in rows])
    console.print(t)
    for r in rows:
        for err in (r["error"], r.get("echo_error")):
            if err:
                console.print(f"N={r['robots']} {r['transport']}: {err}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--robots", default="2,8", help="colony sizes, comma-separated (default 2,8)")
    p.add_argument("--generations", type=int, default=20, help="generations of each run (default 20)")
    p.add_argument("--transports", default="zenoh,inproc", help="comma-separated, of zenoh and inproc (default both)")
    p.add_argument("--json", metavar="FILE", help="also write the rows as JSON to FILE")
    args = p.parse_args(argv)
    try:
        sizes = [int(x) for x in args.robots.split(",")]
    except ValueError:
        p.error(f"--robots: comma-separated integers, got {args.robots!r}")
    if args.generations < 1 or any(n < 1 for n in sizes):
        p.error("--robots and --generations must be at least 1")
    transports = args.transports.split(",")
    if not transports or not set(transports) <= {"zenoh", "inproc"}:
        p.error(f"--transports: zenoh and/or inproc, got {args.transports!r}")
    load = os.getloadavg()[0]
    rows = [measure(n, t, args.generations) for n in sizes for t in transports]
    render(Console(), rows)
    if args.json:
        Path(args.json).write_text(json.dumps({"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                                               "loadavg_before": round(load, 2), "rows": rows}, indent=2) + "\n")
    return 0 if not any(r["error"] or r.get("echo_error") for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
