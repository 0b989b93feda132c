"""A bare echo robot for bench/ticks.py: answers every sense at once with a fixed, pre-encoded act.

No brain, no decoding: it subscribes to its own sense key, and its callback only puts the
same act bytes (the size of a real robot's act) on its act key, with congestion control BLOCK,
as services/robot_node.py does. It declares its liveliness token once ready and exits on
SIGTERM / SIGINT, closing its session.

    python -m bench.echo_robot --connect tcp/127.0.0.1:7447 --colony NAME --id K
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading

from pega.core.interface import Action, Command, Phase
from pega.services import bus, keys, wire


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="echo_robot", description=__doc__.splitlines()[0])
    p.add_argument("--connect", required=True, help="router endpoint, e.g. tcp/127.0.0.1:7447")
    p.add_argument("--colony", required=True)
    p.add_argument("--id", type=int, required=True)
    args = p.parse_args(argv)
    bus.check_endpoint(args.connect)
    colony = keys.check_colony(args.colony)
    act = wire.encode_act(args.id, 12345, Command(Action.FORWARD, False, None, Phase.EVALUATE), None)
    done = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: done.set())
    with bus.open_client(args.connect) as session:
        pub = session.declare_publisher(keys.act(colony, args.id), congestion_control=bus.BLOCK)

        def on_sense(_sample) -> None:
            pub.put(act)

        sub = session.declare_subscriber(keys.sense(colony, args.id), on_sense)
        token = session.liveliness().declare_token(keys.alive(colony, args.id))
        done.wait()
        token.undeclare()
        sub.undeclare()
        pub.undeclare()
    return 0


if __name__ == "__main__":
    sys.exit(main())
