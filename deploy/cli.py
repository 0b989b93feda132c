"""The `pega` command line: run, monitor, robot, world."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from services.config import ColonyConfig, ConfigError, load


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message: str):  # noqa: D102
        self.exit(2, f"{self.prog}: error: {message}\n")


def int_at_least(minimum: int):
    """An argparse type: an integer >= minimum, with a message naming the bound."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}")
        return value
    return parse


positive_int, nonneg_int = int_at_least(1), int_at_least(0)


def endpoint(text: str) -> str:
    from services.bus import check_endpoint

    try:
        return check_endpoint(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def colony_name(text: str) -> str:
    from services.keys import check_colony

    try:
        return check_colony(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def build_parser() -> Parser:
    p = Parser(prog="pega", description="Physically Embedded Genetic Algorithm: robot colonies over Zenoh.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)

    r = sub.add_parser("run", help="run a colony (N robot processes + a world over Zenoh, or inproc)",
                       description="Run a colony and write DIR/generations.jsonl, config.toml, summary.json.")
    r.add_argument("--config", type=Path, help="a colony TOML file (command-line values override it)")
    r.add_argument("--task", help="task to learn (default phototaxis)")
    r.add_argument("--robots", type=positive_int, help="colony size (default 2)")
    r.add_argument("--generations", type=positive_int, help="generations per robot (default 30)")
    r.add_argument("--seed", type=nonneg_int, help="seed of the first run (default 1)")
    r.add_argument("--runs", type=positive_int, help="independent runs (default 1)")
    r.add_argument("--out", type=Path, help="run directory (default runs/<task>-<robots>r-s<seed>)")
    r.add_argument("--transport", choices=("zenoh", "inproc"), help="default zenoh")
    r.add_argument("--colony", type=colony_name, help="colony name: keys live under pega/<colony>/")
    r.add_argument("--jobs", type=positive_int, default=1, help="parallel runs (inproc only)")
    r.add_argument("--force", action="store_true", help="overwrite an existing run directory")
    r.add_argument("--quiet", action="store_true", help="no live progress")
    r.add_argument("--record", type=nonneg_int, metavar="K",
                   help="record the world state every K ticks into runs/NNN/states.msgpack (for replay)")
    g = r.add_mutually_exclusive_group()
    g.add_argument("--listen", type=endpoint, help="embedded router endpoint (default a free loopback port)")
    g.add_argument("--connect", type=endpoint, help="use an existing router instead of embedding one")

    m = sub.add_parser("monitor", help="watch a running colony (subscribes only)")
    m.add_argument("--connect", type=endpoint, default="tcp/127.0.0.1:7447")
    m.add_argument("--colony", type=colony_name, default="default")
    m.add_argument("--robots", type=positive_int, help="colony size (default: learned from the bus)")
    m.add_argument("--seconds", type=float, help="stop after this many seconds (default: until Ctrl-C)")

    from . import view_cli

    view_cli.add_parsers(sub)
    sub.add_parser("robot", help="run one robot process (used by the launcher)", add_help=False)
    sub.add_parser("world", help="run the world process (used by the launcher)", add_help=False)
    return p


def _resolve_run(args) -> ColonyConfig:
    base = load(args.config) if args.config else ColonyConfig()
    return base.with_run(task=args.task, robots=args.robots, generations=args.generations,
                         seed=args.seed, runs=args.runs, transport=args.transport, colony=args.colony,
                         record_every=args.record)


def cmd_run(args) -> int:
    from rich.console import Console

    from .launcher import launch
    from .progress import ColonyView
    from .report_table import print_summary

    console = Console(stderr=True)
    cfg = _resolve_run(args)
    if args.jobs > 1 and cfg.run.transport != "inproc":
        raise ConfigError("--jobs > 1 needs --transport inproc (zenoh runs share one bus)")
    out = args.out or Path("runs") / f"{cfg.run.task}-{cfg.run.robots}r-s{cfg.run.seed}"
    if (out / "generations.jsonl").exists() and not args.force:
        raise ConfigError(f"{out} already holds a run; pass --force to overwrite or choose another --out")
    view = ColonyView(cfg.run.robots, cfg.run.generations, cfg.run.runs, title=cfg.run.task)
    live = None if args.quiet else view.live(console)
    interrupted = False
    try:
        if live:
            live.start()
        summary = launch(cfg, out, listen=args.listen, connect=args.connect, jobs=args.jobs, view=view)
    except KeyboardInterrupt:
        interrupted = True
        summary = json.loads((out / "summary.json").read_text())
    finally:
        if live:
            live.stop()
    print_summary(summary, out, console)
    if interrupted:
        console.print(f"[yellow]interrupted[/]: every process stopped; the records so far are in {out}")
        return 0
    return 1 if summary.get("failed_runs") else 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "robot":
        from services.robot_node import main as robot_main

        return robot_main(argv[1:])
    if argv and argv[0] == "world":
        from services.world_node import main as world_main

        return world_main(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        if args.command == "run":
            return cmd_run(args)
        if args.command == "monitor":
            from .monitor import monitor

            return monitor(args.connect, args.colony, args.robots, args.seconds)
        from . import view_cli

        handled = view_cli.run(args)
        if handled is not None:
            return handled
    except ConfigError as exc:
        print(f"pega {args.command}: error: {exc}", file=sys.stderr)
        return 2
    return 2


if __name__ == "__main__":
    sys.exit(main())
