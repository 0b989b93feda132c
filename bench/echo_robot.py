"""A bare echo robot for bench/lean_echo.py: answers every sense at once with a fixed, pre-encoded act.

No brain, no decoding: it subscribes to its own sense key, and its callback only puts the
same act bytes (the size of a real robot's act) on its act key, with congestion control BLOCK,
as services/robot_node.py does (``--express``: Zenoh's express option, as ``pega run
--express`` gives the robots). It declares its liveliness token once ready and exits on
SIGTERM / SIGINT, closing its session. ``serve`` is that skeleton, which bench/zenoh_floor.py
shares.

    python -m bench.echo_robot --connect tcp/127.0.0.1:7447 --colony NAME --id K
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading

from pega.services import bus, keys


def serve(connect: str, colony: str, robot: int, sense_key: str, reply: bytes | None,
          express: bool = False) -> None:
    """Join the router at ``connect`` as robot ``robot`` of ``colony``: subscribe to ``sense_key``,
    put ``reply`` (unless None) on the robot's act key for each sample, hold its liveliness token;
    return on SIGTERM / SIGINT, every declaration undone."""
    done = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: done.set())
    with bus.open_client(bus.check_endpoint(connect)) as session:
        pub = session.declare_publisher(keys.act(colony, robot), congestion_control=bus.BLOCK, express=express)

        def on_sense(_sample) -> None:
            pub.put(reply)

        sub = session.declare_subscriber(sense_key, on_sense if reply is not None else lambda _sample: None)
        token = session.liveliness().declare_token(keys.alive(colony, robot))
        done.wait()
        token.undeclare()
        sub.undeclare()
        pub.undeclare()


def parse(prog: str, description: str, argv: list[str] | None) -> argparse.Namespace:
    """--connect, --colony, --id and --express, checked."""
    p = argparse.ArgumentParser(prog=prog, description=description)
    p.add_argument("--connect", required=True, help="router endpoint, e.g. tcp/127.0.0.1:7447")
    p.add_argument("--colony", required=True)
    p.add_argument("--id", type=int, required=True)
    p.add_argument("--express", action="store_true", help="express act publisher")
    p.add_argument("--reply-bytes", type=int, help="reply with this many zero bytes instead of an encoded act")
    args = p.parse_args(argv)
    args.colony = keys.check_colony(args.colony)
    return args


def main(argv: list[str] | None = None) -> int:
    from pega.core.interface import Action, Command, Phase
    from pega.services import wire

    args = parse("echo_robot", __doc__.splitlines()[0], argv)
    act = (bytes(args.reply_bytes) if args.reply_bytes is not None else
           wire.encode_act(args.id, 12345, Command(Action.FORWARD, False, None, Phase.EVALUATE), None))
    serve(args.connect, args.colony, args.id, keys.sense(args.colony, args.id), act, args.express)
    return 0


if __name__ == "__main__":
    sys.exit(main())
