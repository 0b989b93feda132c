"""CLI entry points of the arena view: `pega view` and `pega replay` (see deploy/view.py)."""

from __future__ import annotations

import argparse


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Add the view's subcommands to the `pega` parser."""


def run(args: argparse.Namespace) -> int | None:
    """Run a view subcommand, or return None when ``args`` is not one of them."""
    return None
