"""The final summary table printed after `pega run`."""

from __future__ import annotations

from pathlib import Path

from rich.table import Table


def _f(x, fmt="{:.1f}") -> str:
    return "-" if x is None else fmt.format(x)


def print_summary(summary: dict, out: Path, console) -> None:
    t = Table(title=f"{summary.get('transport', '')} colony — results in {out}")
    for col in ("run", "end", "ticks", "sim min", "wall s", "tick/s", "F 1-5", "F -5", "best",
                "dead", "drop"):
        t.add_column(col, justify="right", no_wrap=True)
    for s in summary.get("runs", []):
        dropped = sum((s.get("transport") or {}).get("dropped", {}).values())
        t.add_row(str(s["run"]), s["end"], str(s["ticks"]), f"{s['t_sim'] / 60:.1f}", f"{s['wall_s']:.1f}",
                  f"{s['ticks_per_s']:.0f}", _f(s["first5_mean"]), _f(s["last5_mean"]),
                  _f(s["final_best_mean"]), str(s["world"]["deaths"]), str(dropped))
    console.print(t)
    console.print("F 1-5 / F -5: mean fitness of the first / last 5 generations; best: mean final best")
    if summary.get("restarts"):
        console.print(f"robot processes restarted: {summary['restarts']}")
    if summary.get("world_restarts"):
        console.print(f"world processes restarted from a checkpoint: {summary['world_restarts']}")
    resumed = {s["run"]: s["resumed_at_ticks"] for s in summary.get("runs", []) if s.get("resumed_at_ticks")}
    if resumed:
        console.print("resumed from checkpoints: " + ", ".join(
            f"run {r} at tick{'s' if len(t) > 1 else ''} {', '.join(map(str, t))}" for r, t in resumed.items()))
    console.print(f"wall time {summary.get('wall_s', 0):.1f} s")
