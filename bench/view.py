"""The arena view's cost: render rate at N = 256, and the colony's tick rate with and without a view.

    .venv/bin/python bench/view.py [--quick] [--repeats R] [--json FILE]

Measures, in one run:
  1. render fps, N = 256 — a synthetic 256-robot state (10 x 10 m arena, 3 boxes, seeded random
     poses, phases, IR triggers, beacons, 20 IR links, 5 dead robots, 20 generations of records in
     the panel) drawn by deploy.view into a 1100x700 window on SDL's dummy driver (headless):
     (a) `render` alone, (b) the live path per frame — decode a fresh msgpack state payload
     (LiveModel.on_state_bytes + pump), render, display.flip.
  2. colony slowdown — a Zenoh colony (deploy.launcher.launch with an embedded router on a free
     loopback endpoint; a world process and N robot processes; phototaxis, seed 1, so both runs
     make exactly the same ticks) with no view, then with `pega view --connect EP --colony C`
     attached (a separate process, headless, 30 fps cap, started before the colony so it also
     exercises "waiting for colony state"), alternated R times. ticks/s is the run's own figure
     from summary.json (the colony loop only). The view reports frames drawn, states received and
     its CPU seconds. N = 8, 16. The view runs at its default low priority (SCHED_IDLE);
     --normal-too adds runs with `--priority normal` for comparison.
Every process started is stopped by PID. Loopback only.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from deploy import view  # noqa: E402
from deploy.launcher import launch  # noqa: E402
from services import bus, wire  # noqa: E402
from services.config import ColonyConfig  # noqa: E402

WINDOW = (1100, 700)
TARGET_FPS = 30.0
MAX_SLOWDOWN = 0.05


def synthetic_state(n: int, tick: int, rng: random.Random) -> dict:
    arena = {"w": 10.0, "h": 10.0, "robot_r": 0.08, "lamp_r": 0.15, "ir_angle_deg": 30.0, "ir_reach": 0.2,
             "boxes": [[2.0, 2.0, 0.15], [7.0, 3.0, 0.15], [5.0, 8.0, 0.15]]}
    dead = [i for i in range(n) if i % 50 == 7]
    robots = [[i, round(rng.uniform(0.2, 9.8), 4), round(rng.uniform(0.2, 9.8), 4), round(rng.uniform(-3.1, 3.1), 4),
               i % 4, i not in dead, rng.random() < 0.3, rng.random() < 0.3, i % 4 in (1, 2)] for i in range(n)]
    links = [[i, i + 1] for i in range(0, 40, 2)]
    return {"tick": tick, "t_sim": round(tick * 0.1, 3), "tps": 123.4, "run": 0, "robots": robots,
            "light": [5.0, 5.0], "links": links, "arena": arena, "dead": dead, "done": [],
            "counters": {"dropped": {}, "deadlines_missed": 0}}


def bench_render(n: int = 256, seconds: float = 3.0) -> dict:
    import pygame

    rng = random.Random(1)
    states = [synthetic_state(n, t, rng) for t in range(60)]
    payloads = [wire.encode_state(s) for s in states]
    stats = view.ColonyStats()
    for g in range(20):
        for i in range(n):
            stats.add({"run": 0, "robot": i, "generation": g, "t_sim": 15.0 * g, "fitness": rng.uniform(0, 100),
                       "best_fitness": rng.uniform(50, 100)})
    pygame.display.init()
    pygame.font.init()
    screen = pygame.display.set_mode(WINDOW)
    options = view.ViewOptions(title="bench 256")
    view.render(screen, states[0], stats.fitness_by_robot(), options, stats)  # warm the caches

    def rate(frame) -> float:
        k, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            frame(k)
            k += 1
        return k / (time.perf_counter() - t0)

    render_only = rate(lambda k: view.render(screen, states[k % 60], stats.fitness_by_robot(), options, stats))
    model = view.LiveModel()
    for rid, row in stats.latest.items():
        model.stats.setdefault(0, view.ColonyStats()).latest[rid] = row
    model.stats[0].by_gen = stats.by_gen

    def live_frame(k):
        model.on_state_bytes(payloads[k % 60])
        pygame.event.pump()
        model.render(screen, options)
        pygame.display.flip()

    live = rate(live_frame)
    pygame.display.quit()
    return {"robots": n, "window": list(WINDOW), "render_fps": round(render_only, 1),
            "live_frame_fps": round(live, 1), "state_bytes": len(payloads[0])}


def _spawn_view(endpoint: str, colony: str, log: Path, priority: str) -> subprocess.Popen:
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy",
               PYTHONPATH=os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p))
    return subprocess.Popen([sys.executable, "-m", "deploy.cli", "view", "--connect", endpoint, "--colony", colony,
                             "--fps", str(TARGET_FPS), "--report", "--exit-on-end", "--seconds", "600",
                             "--priority", priority],
                            stdout=subprocess.PIPE, stderr=open(log, "wb"), stdin=subprocess.DEVNULL, env=env)


def colony_run(n: int, generations: int, view_priority: str | None, work: Path) -> dict:
    """One colony run; ``view_priority`` None: no view, else `pega view --priority view_priority`."""
    with_view = view_priority is not None
    colony = f"bv{n}{view_priority or ''}"
    cfg = ColonyConfig().with_run(robots=n, generations=generations, seed=1, colony=colony)
    out = Path(tempfile.mkdtemp(prefix=f"{colony}-", dir=work))
    endpoint = bus.free_endpoint()
    viewer = _spawn_view(endpoint, colony, out / "view.log", view_priority) if with_view else None
    try:
        summary = launch(cfg, out, listen=endpoint)
        report = None
        if viewer is not None:
            try:
                stdout, _ = viewer.communicate(timeout=30)
                lines = [ln for ln in stdout.decode().splitlines() if ln.startswith("{")]
                report = json.loads(lines[-1]) if lines else None
            except subprocess.TimeoutExpired:
                pass
    finally:
        if viewer is not None and viewer.poll() is None:
            viewer.terminate()
            try:
                viewer.wait(5)
            except subprocess.TimeoutExpired:
                viewer.kill()
                viewer.wait()
    run = summary["runs"][0]
    res = {"robots": n, "view": view_priority or "none", "ticks": run["ticks"], "wall_s": run["wall_s"],
           "ticks_per_s": run["ticks_per_s"], "end": run["end"]}
    if report:
        res["view_frames"] = report["frames"]
        res["view_states"] = report["states"]
        res["view_fps"] = round(report["frames"] / run["wall_s"], 1) if run["wall_s"] else None
        res["view_cpu_cores"] = round(report["cpu_s"] / report["wall_s"], 3) if report["wall_s"] else None
    return res


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="shorter runs (noisier)")
    p.add_argument("--repeats", type=int, default=None, help="alternations of without/with view (default 3, quick 1)")
    p.add_argument("--json", type=Path, help="also write the results here")
    p.add_argument("--normal-too", action="store_true",
                   help="also measure a view at normal priority (`pega view --priority normal`)")
    args = p.parse_args()
    repeats = args.repeats or (1 if args.quick else 3)
    gens = {8: 3, 16: 2} if args.quick else {8: 10, 16: 5}
    out: dict = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                             "platform": platform.platform()}}
    out["render"] = r = bench_render(256, 1.5 if args.quick else 4.0)
    print(f"render N=256 {WINDOW[0]}x{WINDOW[1]}: {r['render_fps']} fps render only, "
          f"{r['live_frame_fps']} fps decode+render+flip (target >= {TARGET_FPS:g})", flush=True)
    out["colony"] = []
    variants = ["none", "low"] + (["normal"] if args.normal_too else [])
    with tempfile.TemporaryDirectory(prefix="pega-bench-view-") as tmp:
        for n, g in gens.items():
            rows = []
            for k in range(repeats):
                order = variants[k % len(variants):] + variants[:k % len(variants)]
                for variant in order:
                    res = colony_run(n, g, None if variant == "none" else variant, Path(tmp))
                    rows.append(res)
                    extra = (f"  view: {res.get('view_fps')} fps, {res.get('view_states')} states, "
                             f"{res.get('view_cpu_cores')} cores") if variant != "none" else ""
                    label = "no view" if variant == "none" else f"view ({variant} priority)"
                    print(f"  N={n:<3} {label:<24} ticks={res['ticks']} {res['ticks_per_s']:8.1f} ticks/s{extra}",
                          flush=True)
            base = statistics.mean(x["ticks_per_s"] for x in rows if x["view"] == "none")
            summary = {"robots": n, "generations": g, "repeats": repeats, "ticks_per_s_without": round(base, 1),
                       "runs": rows}
            for variant in variants[1:]:
                viewed = statistics.mean(x["ticks_per_s"] for x in rows if x["view"] == variant)
                slow = 1 - viewed / base
                summary[f"ticks_per_s_with_{variant}"] = round(viewed, 1)
                summary[f"slowdown_{variant}"] = round(slow, 4)
                summary[f"view_fps_{variant}"] = round(statistics.mean(
                    x.get("view_fps") or 0 for x in rows if x["view"] == variant), 1)
                print(f"N={n}: {base:.1f} ticks/s without a view, {viewed:.1f} with one ({variant} priority, "
                      f"{summary[f'view_fps_{variant}']} fps): slowdown {100 * slow:.1f}% "
                      f"(limit {100 * MAX_SLOWDOWN:.0f}%)", flush=True)
            out["colony"].append(summary)
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
