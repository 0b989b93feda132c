"""The Zenoh configuration, built in one place: mode, endpoints, scouting off, lease."""

from __future__ import annotations

import json
import socket

import zenoh


def free_endpoint() -> str:
    """A loopback TCP endpoint on a port that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def check_endpoint(ep: str) -> str:
    """Return ``ep`` if it looks like a Zenoh endpoint 'proto/host:port'; else ValueError."""
    proto, _, rest = ep.partition("/")
    host, _, port = rest.rpartition(":")
    if proto not in ("tcp", "udp", "unixsock-stream", "tls", "quic") or not host or not port.isdigit():
        raise ValueError(f"endpoint {ep!r} must look like tcp/127.0.0.1:7447")
    return ep


def config(mode: str, listen: str | None = None, connect: str | None = None,
           lease_ms: int | None = None) -> zenoh.Config:
    """A Zenoh config: 'router' listening on ``listen`` or 'client' connecting to ``connect``."""
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(mode))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("scouting/gossip/enabled", "false")
    if listen:
        c.insert_json5("listen/endpoints", json.dumps([listen]))
    if connect:
        c.insert_json5("connect/endpoints", json.dumps([connect]))
        c.insert_json5("connect/timeout_ms", "10000")
    if mode == "router" and not listen:
        c.insert_json5("listen/endpoints", "[]")
    if lease_ms:
        c.insert_json5("transport/link/tx/lease", str(lease_ms))
    return c


def open_client(connect: str, lease_ms: int | None = None) -> zenoh.Session:
    """A client session to the router at ``connect``."""
    return zenoh.open(config("client", connect=connect, lease_ms=lease_ms))


def open_router(listen: str) -> zenoh.Session:
    """An embedded router listening on ``listen`` (loopback by default)."""
    return zenoh.open(config("router", listen=listen))


BLOCK = zenoh.CongestionControl.BLOCK
DROP = zenoh.CongestionControl.DROP
