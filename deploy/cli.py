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


def _common_run_options(p, runs_default="1") -> None:
    p.add_argument("--robots", type=positive_int, help="colony size (default 2)")
    p.add_argument("--generations", type=positive_int, help="generations per robot (default 30)")
    p.add_argument("--seed", type=nonneg_int, help="seed of the first run (default 1)")
    p.add_argument("--runs", type=positive_int,
                   help=f"independent runs (default {runs_default or 'the experiment file: 10'})")
    p.add_argument("--out", type=Path, help="run directory (default runs/<name>-s<seed>)")
    p.add_argument("--transport", choices=("zenoh", "inproc"), help="default zenoh")
    p.add_argument("--colony", type=colony_name, help="colony name: keys live under pega/<colony>/")
    p.add_argument("--jobs", type=positive_int, default=1,
                   help="runs at once (inproc: worker processes; zenoh: colonies <colony>.<k> on one router)")
    p.add_argument("--force", action="store_true", help="overwrite an existing run directory")
    p.add_argument("--quiet", action="store_true", help="no live progress")
    p.add_argument("--record", type=nonneg_int, metavar="K",
                   help="record the world state every K ticks into runs/NNN/states.msgpack (for replay)")
    p.add_argument("--checkpoint", type=nonneg_int, metavar="K",
                   help="checkpoint world and robots every K ticks (runs/NNN/checkpoint.msgpack) so "
                        "--resume continues from there; K is part of the configuration (default 0: off)")
    p.add_argument("--resume", type=Path, metavar="DIR",
                   help="continue the interrupted runs in DIR (its config.toml) from their last checkpoint, "
                        "or from their start; finished runs are kept. Records equal an uninterrupted run's")
    p.add_argument("--view", action="store_true", help="zenoh: open the arena view (pega view) on this colony")
    p.add_argument("--restart-dead", action="store_true",
                   help="zenoh: restart a robot process that crashes, from its state file")
    p.add_argument("--remote-ids", metavar="IDS",
                   help="zenoh: robots (0-3, all) that other hosts run with `pega robots`; not started here")
    p.add_argument("--secure", action="store_true",
                   help="zenoh: the embedded router demands per-run credentials (DIR/secrets/) and applies "
                        "access-control rules (docs/security.md)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--listen", type=endpoint, help="embedded router endpoint (default a free loopback port)")
    g.add_argument("--connect", type=endpoint, help="use an existing router instead of embedding one")


def build_parser() -> Parser:
    p = Parser(prog="pega", description="Physically Embedded Genetic Algorithm: robot colonies over Zenoh.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)

    r = sub.add_parser("run", help="run a colony (N robot processes + a world over Zenoh, or inproc)",
                       description="Run a colony and write DIR/generations.jsonl, config.toml, summary.json.")
    r.add_argument("--config", type=Path, help="a colony TOML file (command-line values override it)")
    r.add_argument("--task", help="task to learn (default phototaxis)")
    _common_run_options(r)

    from .experiments import ALL, EXPERIMENTS

    e = sub.add_parser("experiment", help="run one of the paper's experiments (experiments/NAME.toml) and report it",
                       description="Run an experiment of the paper (or learn-all) and write its report.")
    e.add_argument("name", choices=ALL, metavar="NAME", help="one of: " + ", ".join(ALL))
    _common_run_options(e, runs_default=None)

    rep = sub.add_parser("report", help="figures, tables and statistics of a run directory")
    rep.add_argument("dir", type=Path, help="a run directory (pega run / experiment) or a sweep directory")
    rep.add_argument("--threshold", type=float, help="sweeps: fitness threshold for time-to-threshold "
                                                      "(default 80%% of the best final mean)")

    rp = sub.add_parser("reproduce", help="run all six paper experiments + learn-all and write the full report")
    rp.add_argument("--out", type=Path, required=True)
    rp.add_argument("--jobs", type=positive_int, default=2, help="runs at once (default 2: both cores)")
    rp.add_argument("--transport", choices=("zenoh", "inproc"), default="inproc")
    rp.add_argument("--runs", type=positive_int, help="runs per experiment (default 10)")
    rp.add_argument("--generations", type=positive_int, help="generations (default 30)")
    rp.add_argument("--only", help=f"comma-separated subset of: {', '.join(EXPERIMENTS)}")
    rp.add_argument("--force", action="store_true", help="redo experiments already in --out")
    rp.add_argument("--quiet", action="store_true")

    sw = sub.add_parser("sweep", help="colony sizes x methods, resumable; `pega report DIR` draws it",
                        description="Run every (method, colony size) combination with the same simulated-time "
                                    "budget; rerun with the same arguments to resume.")
    sw.add_argument("--task", default="phototaxis")
    sw.add_argument("--sizes", default="1,2,4,8", help="colony sizes, e.g. 1,2,4,8,16,32")
    sw.add_argument("--method", default="pega,pgta,single,random", help="methods: pega, pgta, single, random")
    sw.add_argument("--runs", type=positive_int, default=10)
    sw.add_argument("--generations", type=positive_int, default=30,
                    help="budget: this many PEGA generations of simulated time (evaluation + seek budget each)")
    sw.add_argument("--seed", type=nonneg_int, default=1)
    sw.add_argument("--out", type=Path, required=True)
    sw.add_argument("--config", type=Path, help="base colony TOML")
    sw.add_argument("--density", type=float, help="robots per m² (default 2/9: the 2-robot 3x3 m arena); "
                                                   "the arena grows with the colony")
    sw.add_argument("--arena", help="fixed arena WxH in metres instead (crowding)")
    sw.add_argument("--transport", choices=("zenoh", "inproc"), default="inproc")
    sw.add_argument("--jobs", type=positive_int, default=2)
    sw.add_argument("--quiet", action="store_true")

    rb = sub.add_parser("robots", help="run some robot processes here for a colony whose world is elsewhere",
                        description="Join a colony launched on another host with `pega run --remote-ids`.")
    rb.add_argument("--connect", type=endpoint, required=True, help="the router, e.g. tcp/HOST:7447")
    rb.add_argument("--colony", type=colony_name, default="default")
    rb.add_argument("--ids", required=True, help="robot ids to run here: 0-3, 0-1,4 or all")
    rb.add_argument("--idle", type=float, default=10.0, help="give up after this many seconds without a run")
    rb.add_argument("--credentials-dir", type=Path, metavar="DIR",
                    help="a secure colony: directory holding robot-K.json (copied from the world host's DIR/secrets/)")

    sc = sub.add_parser("secrets", help="make (or keep) the credentials of a secure colony in DIR/secrets/",
                        description="Generate the credentials `pega run --secure --out DIR` will use, e.g. "
                                    "to copy robot-K.json to other hosts before the run starts.")
    sc.add_argument("--out", type=Path, required=True, help="the run directory")
    sc.add_argument("--robots", type=positive_int, required=True, help="colony size")

    m = sub.add_parser("monitor", help="watch a running colony (subscribes only)")
    m.add_argument("--connect", type=endpoint, default="tcp/127.0.0.1:7447")
    m.add_argument("--colony", type=colony_name, default="default")
    m.add_argument("--robots", type=positive_int, help="colony size (default: learned from the bus)")
    m.add_argument("--seconds", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    m.add_argument("--credentials", type=Path, metavar="FILE",
                   help="a secure colony: the monitor's credentials (DIR/secrets/monitor.json)")

    from . import view_cli

    view_cli.add_parsers(sub)
    sub.add_parser("robot", help="run one robot process (used by the launcher)", add_help=False)
    sub.add_parser("world", help="run the world process (used by the launcher)", add_help=False)
    return p


FIXED_ON_RESUME = ("config", "task", "robots", "generations", "seed", "runs", "transport", "colony",
                   "record", "checkpoint", "out", "force")


def _resolve_run(args, base: ColonyConfig | None = None) -> ColonyConfig:
    if getattr(args, "resume", None) is not None:
        return _resume_config(args)
    if base is None:
        base = load(args.config) if getattr(args, "config", None) else ColonyConfig()
    return base.with_run(task=getattr(args, "task", None), robots=args.robots, generations=args.generations,
                         seed=args.seed, runs=args.runs, transport=args.transport,
                         colony=getattr(args, "colony", None), record_every=getattr(args, "record", None),
                         checkpoint_every=getattr(args, "checkpoint", None))


def _resume_config(args) -> ColonyConfig:
    """--resume DIR: the configuration the runs in DIR were started with (nothing may change it)."""
    given = [f"--{k}" for k in FIXED_ON_RESUME if getattr(args, k, None) not in (None, False)]
    if given:
        raise ConfigError(f"--resume continues DIR with its own configuration; drop {', '.join(given)}")
    if not (args.resume / "config.toml").exists():
        raise ConfigError(f"--resume: {args.resume} holds no run (no config.toml)")
    args.out = args.resume
    return load(args.resume / "config.toml")


def _check_out(out: Path, force: bool) -> None:
    if (out / "generations.jsonl").exists() and not force:
        raise ConfigError(f"{out} already holds a run; pass --force to overwrite, choose another --out, "
                          f"or continue it with --resume {out}")


def run_with_progress(cfg: ColonyConfig, out: Path, args, console) -> tuple[dict, bool]:
    """Launch ``cfg`` into ``out`` with live progress; (merged summary, interrupted?)."""
    from .launcher import launch
    from .progress import ColonyView

    view = ColonyView(cfg.run.robots, cfg.run.generations, cfg.run.runs, title=cfg.run.task,
                      table=args.jobs == 1)
    live = None if args.quiet else view.live(console)
    try:
        if live:
            live.start()
        remote = frozenset()
        if getattr(args, "remote_ids", None):
            from .robots import parse_ids

            if cfg.run.transport != "zenoh":
                raise ConfigError("--remote-ids needs --transport zenoh")
            remote = frozenset(parse_ids(args.remote_ids, cfg.run.robots))
        if getattr(args, "secure", False) and (cfg.run.transport != "zenoh" or getattr(args, "connect", None)):
            raise ConfigError("--secure needs --transport zenoh and the embedded router (not --connect)")
        listen = getattr(args, "listen", None)
        if getattr(args, "view", False):
            listen = _start_view(cfg, args, listen)
        return launch(cfg, out, listen=listen, connect=getattr(args, "connect", None),
                      jobs=args.jobs, view=view, remote_ids=remote, resume=args.resume is not None,
                      restart_dead=getattr(args, "restart_dead", False),
                      secure=getattr(args, "secure", False)), False
    except KeyboardInterrupt:
        return json.loads((out / "summary.json").read_text()), True
    finally:
        if live:
            live.stop()
        if getattr(args, "_viewer", None) is not None:
            import subprocess

            from .launcher import stop_all

            try:
                args._viewer.wait(3.0)  # it closes itself on the world's end (--exit-on-end)
            except subprocess.TimeoutExpired:
                stop_all([args._viewer])


def _start_view(cfg: ColonyConfig, args, listen: str | None) -> str:
    """--view: open `pega view` on the colony about to start; the router endpoint to use."""
    from services.bus import free_endpoint

    from .launcher import spawn

    if cfg.run.transport != "zenoh":
        raise ConfigError("--view needs --transport zenoh (the view attaches over the bus)")
    endpoint = getattr(args, "connect", None) or listen or free_endpoint()
    colony = cfg.run.colony if args.jobs == 1 else f"{cfg.run.colony}.0"
    extra = ["--exit-on-end"] if cfg.run.runs == 1 else []
    args._viewer = spawn("deploy.cli", ["view", "--connect", endpoint, "--colony", colony, *extra],
                         Path(args.out or ".") / "logs" / "view.log" if args.out else Path("/dev/null"))
    return listen or (None if getattr(args, "connect", None) else endpoint)


def _launch_command(args, cfg: ColonyConfig, out: Path, after=None) -> int:
    """Shared body of `pega run` and `pega experiment`: launch, summarise, then ``after(out)``."""
    from rich.console import Console

    from .report_table import print_summary

    console = Console(stderr=True)
    if args.resume is None:
        _check_out(out, args.force)
    summary, interrupted = run_with_progress(cfg, out, args, console)
    print_summary(summary, out, console)
    if interrupted:
        console.print(f"[yellow]interrupted[/]: every process stopped; the records so far are in {out}; "
                      f"continue with: pega {args.command}{' ' + args.name if args.command == 'experiment' else ''} "
                      f"--resume {out}")
        return 0
    if after is not None:
        after(out, console)
    return 1 if summary.get("failed_runs") else 0


def cmd_run(args) -> int:
    cfg = _resolve_run(args)
    return _launch_command(args, cfg, args.out or Path("runs") / f"{cfg.run.task}-{cfg.run.robots}r-s{cfg.run.seed}")


def cmd_experiment(args) -> int:
    from analysis.report import write_report

    from .experiments import experiment_config

    def report(out: Path, console) -> None:
        write_report(out, title=args.name)
        console.print(f"report: {out / 'report' / 'summary.md'}")

    cfg = _resolve_run(args, experiment_config(args.name))
    return _launch_command(args, cfg, args.out or Path("runs") / f"{args.name}-s{cfg.run.seed}", report)


def cmd_report(args) -> int:
    from analysis.report import write_report
    from analysis.sweep import write_sweep_report

    try:
        if (Path(args.dir) / "sweep.json").exists():
            s = write_sweep_report(args.dir, threshold=args.threshold)
        else:
            s = write_report(args.dir)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    print((Path(args.dir) / "report" / "summary.md").read_text())
    print(f"figures and tables in {Path(args.dir) / 'report'}")
    return 0 if s else 1


def cmd_reproduce(args) -> int:
    from rich.console import Console

    from .experiments import reproduce

    console = Console(stderr=True)
    return reproduce(args, console)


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
        if args.command == "experiment":
            return cmd_experiment(args)
        if args.command == "report":
            return cmd_report(args)
        if args.command == "reproduce":
            return cmd_reproduce(args)
        if args.command == "robots":
            from .robots import parse_ids, robots_main

            parse_ids(args.ids, robots=1 << 30)
            return robots_main(args.connect, args.colony, args.ids, args.idle,
                               lambda msg: print(f"pega robots: {msg}", file=sys.stderr),
                               credentials_dir=args.credentials_dir)
        if args.command == "secrets":
            from .security import ensure_secrets

            s = ensure_secrets(args.out, args.robots)
            print(f"credentials in {s.dir} (give each process only its own file)")
            return 0
        if args.command == "sweep":
            from rich.console import Console

            from .sweep import sweep

            if args.density is not None and not args.density > 0:
                raise ConfigError(f"--density must be > 0, got {args.density}")
            return sweep(args, Console(stderr=True))
        if args.command == "monitor":
            from .monitor import monitor

            return monitor(args.connect, args.colony, args.robots, args.seconds, credentials=args.credentials)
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
