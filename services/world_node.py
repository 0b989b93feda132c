"""The world process: runs the colony loop with the Zenoh transport and writes the run's records.

Waits until every robot's liveliness token is seen, runs the colony to its end, writes
``<run dir>/generations.jsonl`` and ``summary.json``, publishes ``world/end`` and exits.
"""

from __future__ import annotations

import logging
import signal
import sys
import threading
from pathlib import Path

from pega_core.tasks import get_task

from . import bus, keys, wire
from .colony import run_into
from .node_args import load_node, node_parser
from .zenoh_transport import ZenohTransport

log = logging.getLogger("pega.world")


def main(argv: list[str] | None = None) -> int:
    p = node_parser("pega world", "Run the world process of a colony.")
    p.add_argument("--out", required=True, help="run directory for generations.jsonl and summary.json")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s world: %(message)s")
    cfg, colony = load_node(args, "pega world")
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    out = Path(args.out)
    with bus.open_client(args.connect, credentials=args.credentials) as session:
        transport = ZenohTransport(session, colony, cfg.run.robots, get_task(cfg.run.task).layout.n_bits)
        state_pub = session.declare_publisher(keys.state(colony), congestion_control=bus.DROP)
        end_pub = session.declare_publisher(keys.end(colony), congestion_control=bus.BLOCK)
        joined = transport.wait_joined(cfg.run.join_timeout_s)
        if joined != transport.expected:
            log.warning("robots %s never joined; running without them",
                        sorted(transport.expected - joined))
            transport.give_up_on(transport.expected - joined)
        summary = run_into(cfg, args.run, transport, out, "zenoh",
                           on_state=lambda snap: state_pub.put(wire.encode_state(snap)),
                           should_stop=stop.is_set,
                           extra={"never_joined": sorted(transport.expected - joined)})
        end_pub.put(wire.encode_end(args.run, summary["end"]))
        transport.close()
        state_pub.undeclare()
        end_pub.undeclare()
    return 0 if summary["end"] in ("done", "budget", "stopped") else 1


if __name__ == "__main__":
    sys.exit(main())
