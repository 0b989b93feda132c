"""Ticks per second of the colony loop on each transport, against a bare Zenoh lockstep echo.

    .venv/bin/python bench/ticks.py [--quick] [--json FILE]
    .venv/bin/python bench/ticks.py --echo-work 0,100,200   # only: the echo with work in its loop

Measures, in one run:
  1. zenoh colony  — the full colony: an embedded router in this process (services.bus.open_router
     on a free loopback endpoint), a world process (hosting its robots' router, joined to this
     one) and N robot processes connected to it, all started by
     deploy.launcher (launch -> ZenohColony -> spawn); ticks/s is the run's own figure from
     summary.json (the colony loop only, after every robot joined). N = 2, 8, 32, 64.
  2. inproc colony — services.colony.run_colony with services.inproc.InprocTransport, in this
     process (again through deploy.launcher.launch). N = 2, 8, 64.
  3. zenoh echo    — a bare lockstep echo with the colony's message sizes and keys: a world loop
     in this process puts one encoded Sense per robot on keys.sense (congestion control BLOCK),
     waits (threading.Condition) for all N replies on keys.act, and N bench/echo_robot.py
     processes answer each sense at once with a fixed pre-encoded act. No world, no brains.
     N = 2, 8, 32, 64, each right before the colony of the same N (about the same machine load).

Colony figures include the physics (pymunk world) and the brains; the echo is transport only.
CPU columns are CPU time per tick over the measured window, read from /proc (Linux) and
getrusage: "world+router" is the world process plus this process (the embedded router; for the
echo also its world loop; for inproc everything), "robots" is the sum over robot processes.
"load" is the 1-minute load average when the row ended, "others cores" the CPU the machine's other
processes used meanwhile: the machine may be shared, so compare rows of one run only. For zenoh
colonies, the robots' memory is read once from /proc (VmRSS and Pss summed over the robot processes).
Every process started is stopped by PID (SIGTERM, then SIGKILL), also on errors and Ctrl-C.
Loopback only, multicast scouting off (services.bus.config).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import zenoh
from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script: make the bench package importable
    sys.path.insert(0, str(ROOT))

from bench.cpu import CpuSample, CpuView, cpu_per_tick, run_header  # noqa: E402
from pega.deploy.launcher import launch
from pega.deploy.processes import spawn, stop_all
from pega.core.interface import Action, Command, Phase, Quadrant, Sense
from pega.services import bus, keys, wire
from pega.schemas.config import ColonyConfig

# Generations per colony run (seed 1, phototaxis), chosen so that each run lasts ~10-20 s on the
# 2-core development machine; --quick divides the run length by ~4-6. With a fixed seed the tick
# count of a run is deterministic (and the same on both transports).
GENERATIONS = {
    ("zenoh", 2): 40, ("zenoh", 8): 10, ("zenoh", 32): 2, ("zenoh", 64): 1,
    ("inproc", 2): 150, ("inproc", 8): 20, ("inproc", 64): 2,
}
GENERATIONS_QUICK = {
    ("zenoh", 2): 8, ("zenoh", 8): 2, ("zenoh", 32): 1, ("zenoh", 64): 1,
    ("inproc", 2): 30, ("inproc", 8): 4, ("inproc", 64): 1,
}
ZENOH_N = (2, 8, 32, 64)
INPROC_N = (2, 8, 64)
ECHO_N = (2, 8, 32, 64)
TARGET_RATIO = 0.8  # issue 12: a zenoh colony at >= 0.8x the bare echo at every N (aim past 1)
ECHO = "zenoh echo"
ECHO_ROUTER = "zenoh echo (router)"


@dataclass
class Result:
    kind: str  # "zenoh colony" | "inproc colony" | ECHO | ECHO_ROUTER
    transport: str
    robots: int
    ticks: int = 0
    wall_s: float = 0.0
    ticks_per_s: float = 0.0
    generations: int | None = None
    world_router_ms_per_tick: float | None = None
    robots_ms_per_tick: float | None = None
    others_cores: float | None = None  # CPU other processes of the machine used meanwhile
    end: str = ""
    load: float | None = None  # 1-minute load average at the end of the measurement
    robots_rss_mib: float | None = None  # zenoh colony: VmRSS summed over the robot processes
    robots_pss_mib: float | None = None  # ... and Pss (shared library pages divided among them)
    error: str | None = None
    extra: dict = field(default_factory=dict)

    @property
    def robot_ticks_per_s(self) -> float:
        return self.ticks_per_s * self.robots


# -- colony runs ---------------------------------------------------------------------------------
def colony_run(transport: str, n: int, generations: int, max_ticks: int | None = None,
               world=None, **run) -> Result:
    """One colony run (phototaxis, seed 1); ``max_ticks`` stops it there (a big colony's sample),
    ``world`` (a WorldConfig) replaces the default arena, ``run`` overrides other [run] values."""
    res = Result(f"{transport} colony", transport, n, generations=generations)
    base = ColonyConfig() if world is None else replace(ColonyConfig(), world=world)
    cfg = base.with_run(task="phototaxis", robots=n, generations=generations, seed=1,
                        transport=transport, colony=f"bench-{os.getpid()}-{transport}-{n}",
                        **run)
    if max_ticks:  # as a simulated-time budget: a run that ends on it ends well ("budget")
        cfg = cfg.with_run(sim_minutes=max_ticks * cfg.run.tick_s / 60)
    view = CpuView()
    with tempfile.TemporaryDirectory(prefix="pega-bench-") as d:
        listen = bus.free_endpoint() if transport == "zenoh" else None
        a = CpuSample(0, {})
        try:
            summary = launch(cfg, Path(d), listen=listen,
                             view=view if transport == "zenoh" else None)
        except (KeyboardInterrupt, SystemExit):
            raise
        except Exception as exc:
            res.error = f"{type(exc).__name__}: {exc}"
            return res
        b = CpuSample(0, {})
        runs = summary.get("runs") or []
        if not runs:
            logs = sorted((Path(d) / "logs").glob("world-*.log"))
            tail = logs[0].read_text(errors="replace")[-300:] if logs else ""
            res.error = f"no run summary (world failed?) {tail}".strip()
            return res
        r = runs[0]
        res.ticks, res.wall_s, res.ticks_per_s = r["ticks"], r["wall_s"], r["ticks_per_s"]
        res.end = r["end"]
        res.extra = {"records": r["records"], "transport_counters": r.get("transport", {}),
                     "launch_wall_s": summary.get("wall_s"), "failed_runs": summary.get("failed_runs")}
        if r["end"] not in ("done", "budget" if max_ticks else "done") or summary.get("failed_runs"):
            res.error = f"run ended {r['end']!r}, failed runs {summary.get('failed_runs')}"
    if transport == "inproc":  # brains run inside the world's process, which is this one
        b.tick = res.ticks
        a.t = b.t - res.wall_s  # the colony loop's own wall time, not the launch's
        res.world_router_ms_per_tick, _, res.others_cores = cpu_per_tick(a, b)
    else:
        res.world_router_ms_per_tick, res.robots_ms_per_tick, res.others_cores = view.per_tick()
        mem = [m for m in view.memory.values() if m]
        if mem:
            res.robots_rss_mib = round(sum(m.get("VmRSS", 0) for m in mem) / 1024, 1)
            res.robots_pss_mib = round(sum(m.get("Pss", 0) for m in mem) / 1024, 1)
            res.extra["robot_rss_mib_each"] = round(res.robots_rss_mib / len(mem), 1)
            res.extra["robot_private_mib_each"] = round(sum(m.get("RssAnon", 0) for m in mem) / 1024 / len(mem), 1)
    res.load = round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None
    return res


# -- bare Zenoh lockstep echo --------------------------------------------------------------------
def realistic_sense(tick: int) -> Sense:
    """A typical mid-run sense: a light quadrant, one IR side triggered, no frame received."""
    return Sense(tick=tick, ir_left=True, ir_right=False, light=int(Quadrant.RIGHT), bumper=False,
                 beacon_left=False, beacon_right=True, rx=(), tx_busy=False)


def message_sizes() -> tuple[int, int]:
    sense = wire.encode_sense(realistic_sense(12345))
    act = wire.encode_act(0, 12345, Command(Action.FORWARD, False, None, Phase.EVALUATE), None)
    return len(sense), len(act)


def echo_run(n: int, seconds: float, warmup_s: float, on_router: bool = False,
             join_timeout_s: float = 30.0, work_us: float = 0.0) -> Result:
    """The lockstep echo; the world loop publishes through a client session of the router (world
    -> router -> robot), or with ``on_router`` from the router session itself (world -> robot, the
    colony's hops since the world process hosts its robots' router). ``work_us``: the world loop
    spins that long before each tick's puts, as a colony's world computes its physics there."""
    res = Result(ECHO_ROUTER if on_router else ECHO, "zenoh", n)
    colony = f"bench-{os.getpid()}-echo-{n}"
    endpoint = bus.free_endpoint()
    procs = []
    ids = list(range(n))
    cond = threading.Condition()
    waiting: set[int] = set()
    joined: set[int] = set()
    strays = [0]

    def on_act(sample) -> None:
        rid = keys.robot_of(str(sample.key_expr))
        with cond:
            if rid not in waiting:
                strays[0] += 1
                return
            waiting.discard(rid)
            if not waiting:
                cond.notify_all()

    def on_alive(sample) -> None:
        rid = keys.robot_of(str(sample.key_expr))
        with cond:
            if sample.kind == zenoh.SampleKind.PUT:
                joined.add(rid)
            else:
                joined.discard(rid)
            cond.notify_all()

    with tempfile.TemporaryDirectory(prefix="pega-bench-echo-") as d, \
            bus.open_router(endpoint) as router, \
            (contextlib.nullcontext(router) if on_router else bus.open_client(endpoint)) as world:
        pubs = {i: world.declare_publisher(keys.sense(colony, i), congestion_control=bus.BLOCK) for i in ids}
        subs = [world.declare_subscriber(keys.all_acts(colony), on_act),
                world.liveliness().declare_subscriber(keys.all_alive(colony), on_alive, history=True)]
        senses = {i: wire.encode_sense(realistic_sense(12345)) for i in ids}
        try:
            procs = [spawn("bench.echo_robot", ["--connect", endpoint, "--colony", colony, "--id", str(i)],
                           Path(d) / f"echo-{i:03d}.log") for i in ids]
            deadline = time.monotonic() + join_timeout_s
            with cond:
                while joined != set(ids):
                    left = deadline - time.monotonic()
                    dead = [p.pid for p in procs if p.poll() is not None]
                    if left <= 0 or dead:
                        logs = " | ".join(p.read_text(errors="replace")[-200:]
                                          for p in sorted(Path(d).glob("*.log")) if p.stat().st_size)
                        raise RuntimeError(f"echo robots did not join (joined {sorted(joined)}, "
                                           f"exited {dead}) {logs}".strip())
                    cond.wait(min(left, 0.2))

            work_s = work_us / 1e6

            def tick() -> None:
                if work_s:
                    spin_until = time.perf_counter() + work_s
                    while time.perf_counter() < spin_until:
                        pass
                with cond:
                    waiting.update(ids)
                for i in ids:
                    pubs[i].put(senses[i])
                with cond:
                    while waiting:
                        if not cond.wait(5.0):
                            raise RuntimeError(f"echo robots {sorted(waiting)} did not answer in 5 s")

            t_end = time.perf_counter() + warmup_s
            while time.perf_counter() < t_end:
                tick()
            pids = {p.pid: "robot" for p in procs}
            a = CpuSample(0, pids)
            t0 = time.perf_counter()
            count = 0
            while True:
                for _ in range(50):
                    tick()
                count += 50
                if time.perf_counter() - t0 >= seconds:
                    break
            wall = time.perf_counter() - t0
            b = CpuSample(count, pids)
            res.ticks, res.wall_s = count, round(wall, 3)
            res.ticks_per_s = round(count / wall, 1)
            res.world_router_ms_per_tick, res.robots_ms_per_tick, res.others_cores = cpu_per_tick(a, b)
            res.end = "done"
            res.extra = {"stray_acts": strays[0], "work_us": work_us}
            res.load = round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None
        except (KeyboardInterrupt, SystemExit):
            raise
        except Exception as exc:
            res.error = f"{type(exc).__name__}: {exc}"
        finally:
            stop_all(procs, grace_s=3.0)
            for s in subs:
                s.undeclare()
            for p in pubs.values():
                p.undeclare()
    return res


# -- output --------------------------------------------------------------------------------------
def _fmt(v, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def find(results: list[Result], kind: str, n: int) -> Result | None:
    return next((r for r in results if r.kind == kind and r.robots == n and not r.error), None)


def ratios(results: list[Result], echo_kind: str = ECHO) -> dict[int, float | None]:
    """zenoh colony ticks/s over echo ticks/s, per N measured by both."""
    out = {}
    for n in sorted(set(ZENOH_N) & set(ECHO_N)):
        c, e = find(results, "zenoh colony", n), find(results, echo_kind, n)
        out[n] = round(c.ticks_per_s / e.ticks_per_s, 3) if c and e and e.ticks_per_s else None
    return out


def render(console: Console, results: list[Result], sizes: tuple[int, int], quick: bool) -> None:
    t = Table(title=f"pega ticks per second ({os.cpu_count()} cores{', --quick' if quick else ''})",
              caption="colony = physics (pymunk world) + brains + transport; echo = transport only")
    for name, justify in (("measurement", "left"), ("N", "right"), ("gens", "right"), ("ticks", "right"),
                          ("wall s", "right"), ("ticks/s", "right"), ("robot-ticks/s", "right"),
                          ("CPU ms/tick\nworld+router", "right"), ("CPU ms/tick\nrobots (sum)", "right"),
                          ("others\ncores", "right"), ("load", "right")):
        t.add_column(name, justify=justify, style="bold" if name == "ticks/s" else None)
    for r in results:
        t.add_row(r.kind, str(r.robots), _fmt(r.generations, "d"), str(r.ticks), f"{r.wall_s:.1f}",
                  f"{r.ticks_per_s:,.0f}", f"{r.robot_ticks_per_s:,.0f}",
                  _fmt(r.world_router_ms_per_tick, ".3f"), _fmt(r.robots_ms_per_tick, ".3f"),
                  _fmt(r.others_cores, ".2f"), _fmt(r.load, ".1f"), style="red" if r.error else None)
    console.print(t)
    for r in results:
        if r.error:
            console.print(f"[red]{r.kind} N={r.robots} failed: {r.error}[/red]")
    console.print(
        f"Echo: sense {sizes[0]} B, act {sizes[1]} B (services.wire encodings), BLOCK, lockstep. "
        f"'{ECHO}': the world loop uses a client session of the router "
        f"(world -> router -> robot); '{ECHO_ROUTER}': the world loop publishes from the router session itself "
        "(one hop less: the colony's hops, its world process hosting its robots' router). CPU 'world+router' is the world process plus this process (router; for the "
        "echo also its world loop; for inproc all of it; inproc brains run there). 'others cores': CPU that "
        "other processes of the machine used meanwhile, in cores; above ~0.2 the figures are disturbed.")
    console.print("[bold]The colony figures include physics and brains; the echo has neither.[/bold]")
    for kind in (ECHO, ECHO_ROUTER):
        for n, q in ratios(results, kind).items():
            if q is None:
                console.print(f"ratio zenoh colony / {kind} at N={n}: [red]not available[/red]")
                continue
            mark = "[green]meets[/green]" if q >= TARGET_RATIO else "[red]below[/red]"
            console.print(f"ratio zenoh colony / {kind} at N={n}: [bold]{q:.2f}[/bold] "
                          f"({mark} the target >= {TARGET_RATIO})")


def echo_work(works: list[float], json_path: str | None, quick: bool = False) -> int:
    """``--echo-work``: the echo with a spinning world loop; prints the round trip per tick beside
    the work (tick time minus work), two rounds alternating."""
    console = Console(width=None if sys.stdout.isatty() else 120)
    load, t0 = os.getloadavg()[0], time.perf_counter()
    t = Table(title="bare echo with work in the world loop (round trip = 1/ticks_per_s - work)")
    for name in ("N", "routing", "work µs", "ticks/s", "round trip µs", "round"):
        t.add_column(name, justify="right")
    rows = []
    seconds, warm = (1.0, 0.3) if quick else (2.0, 0.5)
    for rnd in (1, 2):
        for n in (2, 8):
            for work in works:
                for on_router in (True, False):
                    r = echo_run(n, seconds, warm, on_router=on_router, work_us=work)
                    trip = 1e6 / r.ticks_per_s - work if r.ticks_per_s else None
                    rows.append(asdict(r) | {"round_trip_us": trip, "round": rnd})
                    t.add_row(str(n), "world on router" if on_router else "world via router", f"{work:g}",
                              f"{r.ticks_per_s:,.0f}", _fmt(trip, ".0f"), str(rnd),
                              style="red" if r.error else None)
    console.print(t)
    if json_path:
        Path(json_path).write_text(json.dumps({**run_header(quick, time.perf_counter() - t0, load),
                                               "echo_work": rows}, indent=2) + "\n")
    return 1 if any(r["error"] for r in rows) else 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="shorter runs (a smoke test, noisier numbers)")
    p.add_argument("--json", metavar="FILE", help="also write the numbers as JSON to FILE")
    p.add_argument("--codec", action="store_true", help="only the per-message codec cost (bench/codec.py)")
    p.add_argument("--echo-work", metavar="US,...",
                   help="only the echo at N=2 and 8, both routings, with the world loop spinning each of "
                        "these microseconds before every tick (e.g. 0,100,200): what work between "
                        "messages costs the round trip")
    args = p.parse_args(argv)
    if args.echo_work:
        try:
            works = [float(x) for x in args.echo_work.split(",")]
            if any(w < 0 or w > 100_000 for w in works):
                raise ValueError
        except ValueError:
            p.error(f"--echo-work takes comma-separated microseconds in 0..100000, got {args.echo_work!r}")
        return echo_work(works, args.json, quick=args.quick)
    if args.codec:
        import codec

        print(codec.render(codec.measure()))
        return 0

    def on_term(*_):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)  # so that every finally: runs and stops our processes
    console = Console(width=None if sys.stdout.isatty() else 120)
    gens = GENERATIONS_QUICK if args.quick else GENERATIONS
    echo_s, warm_s = (1.0, 0.3) if args.quick else (3.0, 1.0)
    sizes = message_sizes()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else 0.0
    if load > 0.5:
        console.print(f"[yellow]load average {load:.2f} before the bench: other processes compete "
                      "for the cores; see the 'others cores' column[/yellow]")
    results: list[Result] = []
    t0 = time.perf_counter()
    # Each echo runs right before the colony of the same N, so that both see about the same load.
    plan = [(what, n) for n in sorted(set(ECHO_N) | set(ZENOH_N))
            for what in (ECHO, ECHO_ROUTER, "zenoh")
            if n in (ZENOH_N if what == "zenoh" else ECHO_N)] + [("inproc", n) for n in INPROC_N]
    try:
        for what, n in plan:
            label = f"{what if what in (ECHO, ECHO_ROUTER) else what + ' colony'} N={n}"
            with console.status(f"running {label} ..."):
                if what in (ECHO, ECHO_ROUTER):
                    r = echo_run(n, echo_s, warm_s, on_router=what == ECHO_ROUTER)
                else:
                    r = colony_run(what, n, gens[(what, n)])
            results.append(r)
            console.log(f"{label}: {r.ticks_per_s:,.0f} ticks/s over {r.wall_s:.1f} s"
                        + (f" [red]{r.error}[/red]" if r.error else ""))
    except KeyboardInterrupt:
        console.print("[red]interrupted[/red]")
        render(console, results, sizes, args.quick)
        return 130
    total = time.perf_counter() - t0
    render(console, results, sizes, args.quick)
    console.print(f"bench wall time {total:.0f} s")
    if args.json:
        doc = {
            **run_header(args.quick, total, load),
            "message_bytes": {"sense": sizes[0], "act": sizes[1]},
            "results": [asdict(r) | {"robot_ticks_per_s": round(r.robot_ticks_per_s, 1)} for r in results],
            "ratio_colony_over_echo": {str(n): q for n, q in ratios(results, ECHO).items()},
            "ratio_colony_over_echo_world_on_router":
                {str(n): q for n, q in ratios(results, ECHO_ROUTER).items()},
            "target_ratio": TARGET_RATIO,
            "note": "colony figures include physics and brains; the echo is transport only",
        }
        Path(args.json).write_text(json.dumps(doc, indent=2) + "\n")
    return 1 if any(r.error for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
