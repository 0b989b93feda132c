"""The memory floor of a robot process for bench/robot_cost.py: what every robot must load, and nothing of pega.

Python, ``numpy.random`` (each brain's seeded Generator; OpenSSL's libcrypto kept out as the
robot does) and a Zenoh client session with one subscriber, one publisher and a liveliness
token (so the bench sees it join), then it waits for SIGTERM / SIGINT.

    python -m bench.zenoh_floor --connect tcp/127.0.0.1:7447 --colony NAME --id K
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading

sys.modules.setdefault("_hashlib", None)  # type: ignore[assignment]  # as services/robot_node.py

import numpy.random  # noqa: E402,F401  (what the brain's Generator needs)

from pega.services import bus, keys  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="zenoh_floor", description=__doc__.splitlines()[0])
    p.add_argument("--connect", required=True)
    p.add_argument("--colony", required=True)
    p.add_argument("--id", type=int, required=True)
    args = p.parse_args(argv)
    done = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: done.set())
    with bus.open_client(bus.check_endpoint(args.connect)) as session:
        sub = session.declare_subscriber(keys.senses(args.colony, 0), lambda _s: None)
        pub = session.declare_publisher(keys.act(args.colony, args.id), congestion_control=bus.BLOCK)
        token = session.liveliness().declare_token(keys.alive(args.colony, args.id))
        done.wait()
        token.undeclare()
        pub.undeclare()
        sub.undeclare()
    return 0


if __name__ == "__main__":
    sys.exit(main())
