"""What one robot process costs: start-up time and memory (RSS, private, proportional).

    .venv/bin/python bench/robot_cost.py [-n N] [--json FILE]

Starts an embedded router in this process (services.bus.open_router, loopback) and N real robot
processes (``python -m pega.services.robot_node``, as the launcher starts them, each with its
state file) for a colony whose world never starts, so the robots only wait. Start-up time is
from ``subprocess.Popen`` to the robot's liveliness token arriving here (interpreter, imports,
Zenoh session, declarations). Memory is read from /proc once every robot has joined:
VmRSS (what ``ps`` shows: it counts the shared libraries' pages, numpy's and Zenoh's, in full
in every process), RssAnon (the process's own heap: what each more robot really adds) and Pss
(the shared pages divided among the processes that map them). Every process started is
stopped by PID.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script: make the bench package importable
    sys.path.insert(0, str(ROOT))

import zenoh  # noqa: E402

from pega.deploy.processes import spawn, stop_all  # noqa: E402
from pega.schemas.config import ColonyConfig, to_toml  # noqa: E402
from pega.services import bus, keys  # noqa: E402
from bench.cpu import memory_kib  # noqa: E402  (VmRSS, RssAnon, RssFile, Pss of a PID)


def measure(n: int = 4, timeout_s: float = 120.0) -> dict:
    """Start ``n`` robots, time each one's start-up, read their memory; a dict of figures."""
    cfg = ColonyConfig().with_run(robots=max(n, 1), colony=f"cost-{time.monotonic_ns() % 10**9}")
    colony, endpoint = cfg.run.colony, bus.free_endpoint()
    joined: dict[int, float] = {}
    cond = threading.Condition()

    def on_alive(sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            with cond:
                joined.setdefault(keys.robot_of(str(sample.key_expr)), time.perf_counter())
                cond.notify_all()

    procs = []
    with tempfile.TemporaryDirectory(prefix="pega-cost-") as d, bus.open_router(endpoint) as router:
        sub = router.liveliness().declare_subscriber(keys.all_alive(colony), on_alive, history=True)
        (Path(d) / "config.toml").write_text(to_toml(cfg))
        started: dict[int, float] = {}
        try:
            for i in range(n):
                started[i] = time.perf_counter()
                procs.append(spawn("pega.services.robot_node",
                                   ["--config", str(Path(d) / "config.toml"), "--connect", endpoint,
                                    "--colony", colony, "--id", str(i), "--state", str(Path(d) / f"r{i}.state")],
                                   Path(d) / f"robot-{i}.log"))
            # the floor: numpy.random and a Zenoh client session, no brain, codec or node (bench/zenoh_floor.py)
            procs.append(spawn("bench.zenoh_floor", ["--connect", endpoint, "--colony", colony, "--id", str(n)],
                               Path(d) / "floor.log"))
            with cond:
                if not cond.wait_for(lambda: len(joined) >= n + 1, timeout_s):
                    raise RuntimeError(f"only {len(joined)} of {n} robots (and the floor) joined in {timeout_s:g} s")
            time.sleep(0.5)  # let the sessions settle before reading memory (a bench, not a test)
            mem = [memory_kib(p.pid) for p in procs[:n]]
            floor = memory_kib(procs[n].pid)
        finally:
            stop_all(procs, grace_s=5.0)
            sub.undeclare()
    startup = [joined[i] - started[i] for i in range(n)]

    def mib(key: str) -> list[float]:
        return [m[key] / 1024 for m in mem if key in m]

    return {"robots": n, "startup_s_median": round(statistics.median(startup), 3),
            "startup_s_max": round(max(startup), 3), "spawn_to_all_joined_s": round(max(joined.values()) - started[0], 3),
            **{f"{k}_mib_mean": round(statistics.fmean(mib(k)), 1) for k in ("VmRSS", "RssAnon", "RssFile", "Pss")},
            "VmRSS_mib_max": round(max(mib("VmRSS")), 1), "Pss_mib_total": round(sum(mib("Pss")), 1),
            **{f"floor_{k}_mib": round(floor[k] / 1024, 1) for k in ("VmRSS", "RssAnon", "RssFile") if k in floor}}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-n", type=int, default=4, help="robot processes (default 4)")
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args(argv)
    r = measure(args.n)
    print(f"{r['robots']} robot processes: start-up median {r['startup_s_median']:.2f} s (max {r['startup_s_max']:.2f} s); "
          f"VmRSS {r['VmRSS_mib_mean']:.1f} MiB each (max {r['VmRSS_mib_max']:.1f}), of which shared library "
          f"pages {r['RssFile_mib_mean']:.1f}, private {r['RssAnon_mib_mean']:.1f}; "
          f"Pss {r['Pss_mib_mean']:.1f} MiB each, {r['Pss_mib_total']:.0f} MiB in all")
    if "floor_VmRSS_mib" in r:
        print(f"floor (bench/zenoh_floor.py: numpy.random and a Zenoh client session; of pega only services.bus and keys): VmRSS "
              f"{r['floor_VmRSS_mib']:.1f} MiB, of which shared library pages {r.get('floor_RssFile_mib', 0):.1f}, "
              f"private {r.get('floor_RssAnon_mib', 0):.1f}")
    if args.json:
        Path(args.json).write_text(json.dumps(r, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
