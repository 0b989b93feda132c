"""CLI entry points of the arena view: `pega view` and `pega replay` (see deploy/view/).

pygame is imported only when one of these commands runs, so the rest of the CLI stays light.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .cli_types import colony_name, endpoint, nonneg_float, nonneg_int, positive_float, window_size


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Add the view's subcommands to the `pega` parser."""
    v = sub.add_parser("view", help="a window on a running colony: arena, robots, fitness (subscribes only)",
                       description="Open the arena view on a running colony. It only subscribes to "
                                   "pega/<colony>/world/state, robot/*/status and world/end.")
    v.add_argument("--connect", type=endpoint, default="tcp/127.0.0.1:7447",
                   help="the colony's router (default tcp/127.0.0.1:7447)")
    v.add_argument("--colony", type=colony_name, default="default", help="colony name (default 'default')")
    v.add_argument("--credentials", type=Path, metavar="FILE",
                   help="a secure colony: the monitor's credentials (DIR/secrets/monitor.json); with a tls/ "
                        "--connect, ca.crt, monitor.crt and monitor.key beside it")
    v.add_argument("--size", type=window_size, default=(1100, 700), metavar="WxH", help="window size (default 1100x700)")
    v.add_argument("--fps", type=positive_float, default=30.0, help="frame rate cap (default 30)")
    v.add_argument("--seconds", type=positive_float, help="close after this many seconds (default: until q)")
    v.add_argument("--exit-on-end", action="store_true", help="close when the colony's run ends")
    v.add_argument("--snapshot", type=Path, metavar="PNG", help="save the last frame shown as PNG on exit")
    v.add_argument("--priority", choices=("low", "normal"), default="low",
                   help="low (default): run under SCHED_IDLE (Linux; else nice 19) so the view only uses "
                        "CPU the colony leaves")
    v.add_argument("--report", action="store_true",
                   help="print frames drawn, states received and CPU seconds (one JSON line) on exit")
    v.set_defaults(func=run)

    r = sub.add_parser("replay", help="play a recorded run (pega run --record K), or render it to GIF/PNG",
                       description="Play DIR's recorded state stream in the arena view, or render it "
                                   "headless (--gif / --png-dir; no screen needed).")
    r.add_argument("dir", type=Path, metavar="DIR", help="a run directory (DIR/runs/NNN/states.msgpack)")
    r.add_argument("--run", type=nonneg_int, default=0, help="which run (default 0)")
    r.add_argument("--speed", type=positive_float,
                   help="simulated seconds per wall second (window, default 10); with --gif/--png-dir: "
                        "simulated seconds per second of output, one frame per SPEED/FPS s "
                        "(default: every recorded state)")
    out = r.add_mutually_exclusive_group()
    out.add_argument("--gif", type=Path, metavar="OUT.gif", help="render headless into an animated GIF")
    out.add_argument("--png-dir", type=Path, metavar="D", help="render headless into D/frame-NNNNN.png")
    r.add_argument("--from", dest="t_from", type=nonneg_float, metavar="T", help="start at simulated second T")
    r.add_argument("--to", dest="t_to", type=nonneg_float, metavar="T", help="stop at simulated second T")
    r.add_argument("--fps", type=positive_float, help="frames per second (GIF default 10, window 30)")
    r.add_argument("--size", type=window_size, metavar="WxH",
                   help="frame size (window default 1100x700, export default 800x500)")
    r.add_argument("--no-panel", action="store_true", help="arena only, no side panel")
    r.add_argument("--title", help="the panel's title (default 'pega  <DIR name>')")
    r.add_argument("--seconds", type=positive_float, help="close the window after this many seconds")
    r.set_defaults(func=run)


def _fail(command: str, message: str) -> int:
    import sys

    print(f"pega {command}: error: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    """Run `pega view` or `pega replay`."""
    if args.command == "view":
        from pega.schemas.config import ConfigError

        from .security import check_client

        try:
            check_client(args.connect, args.credentials)  # before pygame: a bad file is one line, exit 2
        except ConfigError as exc:
            return _fail("view", str(exc))
        from .view import window
        try:
            return window.run_live(args.connect, args.colony, credentials=args.credentials, size=args.size, fps=args.fps, seconds=args.seconds,
                                   exit_on_end=args.exit_on_end, snapshot=args.snapshot, report=args.report,
                                   low_priority=args.priority == "low")
        except window.WindowError as exc:
            return _fail("view", str(exc)) - 1
    return _replay(args)


def _replay(args: argparse.Namespace) -> int:
    if args.t_from is not None and args.t_to is not None and args.t_from > args.t_to:
        return _fail("replay", f"--from {args.t_from:g} is after --to {args.t_to:g}")
    headless = args.gif is not None or args.png_dir is not None
    if args.gif is not None and args.gif.suffix.lower() != ".gif":
        return _fail("replay", f"--gif {args.gif} must end in .gif")
    from .view.recording import Recording, RecordingError  # no pygame: errors are reported first

    try:
        rec = Recording.load(args.dir, args.run)
    except RecordingError as exc:
        return _fail("replay", str(exc))
    if args.t_from is not None and args.t_from > rec.t_end:
        return _fail("replay", f"--from {args.t_from:g} is after the recording's end ({rec.t_end:g} s)")
    if headless:
        from .view import export

        export.headless()  # before pygame touches the display
    from .view.geometry import ViewOptions

    title = args.title if args.title is not None else f"pega  {args.dir.resolve().name}"
    options = ViewOptions(title=title, panel_w=0 if args.no_panel else 300)
    if headless:
        fps = args.fps or 10.0
        step = args.speed / fps if args.speed else None
        indices = rec.frames(args.t_from, args.t_to, step)
        if not indices:
            return _fail("replay", "no recorded state between --from and --to")
        n = export.export(rec, indices, size=args.size or (800, 500), gif=args.gif, png_dir=args.png_dir,
                          fps=fps, options=options)
        where = args.gif if args.gif is not None else args.png_dir
        print(f"wrote {n} frames ({rec.times[indices[0]]:g}-{rec.times[indices[-1]]:g} s simulated) to {where}")
        return 0
    from .view import window

    try:
        return window.run_replay(rec, speed=args.speed or 10.0, size=args.size or (1100, 700),
                                 fps=args.fps or 30.0, seconds=args.seconds, t_from=args.t_from,
                                 t_to=args.t_to, options=options)
    except window.WindowError as exc:
        return _fail("replay", str(exc)) - 1
