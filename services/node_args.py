"""Command-line arguments shared by the robot and world processes."""

from __future__ import annotations

import argparse
import sys

from . import bus, keys
from pega.schemas.config import ColonyConfig, ConfigError, load


def node_parser(prog: str, description: str) -> argparse.ArgumentParser:
    """A parser with the options every colony process takes: --config, --run, --connect, --colony,
    --express, --credentials."""
    p = argparse.ArgumentParser(prog=prog, description=description)
    p.add_argument("--config", required=True, help="colony config TOML (as written by pega run)")
    p.add_argument("--run", type=int, default=0, help="run index (selects the seed stream)")
    p.add_argument("--connect", required=True, help="router endpoint, e.g. tcp/127.0.0.1:7447")
    p.add_argument("--colony", help="colony name (default: the config's)")
    p.add_argument("--express", action="store_true",
                   help="Zenoh express publishers on the sense and act paths: each message is sent at once, "
                        "never batched with others (records unchanged)")
    p.add_argument("--credentials", metavar="FILE",
                   help="usrpwd credentials file (mode 0600) for a secure colony's router (pega run --secure); "
                        "a tls/ --connect uses ca.crt, <user>.crt and <user>.key beside it")
    return p


def load_node(args: argparse.Namespace, prog: str) -> tuple[ColonyConfig, str]:
    """The config and colony name of a process; a one-line error and exit code 2 if unusable."""
    try:
        cfg = load(args.config)
        bus.check_endpoint(args.connect)
        if getattr(args, "credentials", None) or args.connect.startswith("tls/"):
            bus.client_config(args.connect, credentials=getattr(args, "credentials", None))
        return cfg, keys.check_colony(args.colony or cfg.run.colony)
    except (ConfigError, ValueError) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
