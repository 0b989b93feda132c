"""The memory floor of a robot process for bench/robot_cost.py: what every robot must load (of pega only services.bus and keys).

Python, ``numpy.random`` (each brain's seeded Generator; OpenSSL's libcrypto kept out as the
robot does) and a Zenoh client session with one subscriber, one publisher and a liveliness
token (bench/echo_robot.py's ``serve``, answering nothing), until SIGTERM / SIGINT.

    python -m bench.zenoh_floor --connect tcp/127.0.0.1:7447 --colony NAME --id K
"""

from __future__ import annotations

import sys

sys.modules.setdefault("_hashlib", None)  # type: ignore[assignment]  # as services/robot_node.py

import numpy.random  # noqa: E402,F401  (what the brain's Generator needs)

from bench.echo_robot import parse, serve  # noqa: E402
from pega.services import keys  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    args = parse("zenoh_floor", __doc__.splitlines()[0], argv)
    serve(args.connect, args.colony, args.id, keys.senses(args.colony, 0), None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
