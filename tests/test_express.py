"""`pega run --express` (issue 20): Zenoh's express option on the sense and act publishers changes
how messages travel, never what the colony does. Through the real CLI entry point."""

from __future__ import annotations

from .conftest import records
from .test_commands import _one_line_error, fast, ok, pega  # noqa: F401 (fast: a fixture)


def test_express_run_gives_the_records_of_an_inproc_run(tmp_path, fast):
    base = ("run", "--config", fast, "--robots", 3, "--generations", 2, "--seed", 4, "--quiet")
    ok(pega(*base, "--transport", "zenoh", "--express", "--out", tmp_path / "express"))
    ok(pega(*base, "--transport", "inproc", "--out", tmp_path / "inproc"))
    express = records(tmp_path / "express" / "generations.jsonl")
    assert len(express) == 3 * 2
    assert express == records(tmp_path / "inproc" / "generations.jsonl")
    _one_line_error(pega(*base, "--transport", "inproc", "--express", "--out", tmp_path / "x"),
                    "--express needs --transport zenoh")
    assert not (tmp_path / "x" / "generations.jsonl").exists()


def test_world_and_robot_processes_take_express():
    from pega.services.node_args import node_parser

    p = node_parser("x", "y")
    assert p.parse_args(["--config", "c", "--connect", "tcp/127.0.0.1:1", "--express"]).express is True
    assert p.parse_args(["--config", "c", "--connect", "tcp/127.0.0.1:1"]).express is False
