"""view: serve a running harvester to Foxglove over the WebSocket protocol."""
from __future__ import annotations

import os
import signal
import sys
import threading

NICENESS = 10
"""The view yields the CPU to the node: on a busy machine the stream lags, not the march."""


def register(sub) -> None:
    p = sub.add_parser(
        "view", help="serve a running harvester's topics to Foxglove (WebSocket)",
        description="A Foxglove WebSocket server for a running harvester node: every topic "
                    "it publishes, raw CDR with the ros2msg schemas of the MCAP logs, and its "
                    "parameters. In Foxglove: Open connection -> Foxglove WebSocket -> "
                    "ws://127.0.0.1:8765, then import config/foxglove_layout.json. Arguments "
                    "after --ros-args go to ROS.")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on, and only that one (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8765, help="TCP port (default 8765; 0 = any free)")
    p.add_argument("--namespace", default="/", metavar="NS",
                   help="namespace of the harvester to serve, e.g. /wing1 (default /)")
    p.add_argument("--node", default="harvester_sim", help="node name of the harvester")
    p.set_defaults(func=run, accepts_extra=True)


def run(args) -> int:
    try:
        import foxglove  # noqa: F401 -- an optional dependency with colcon
    except ImportError:
        raise ValueError("view needs the foxglove-sdk package (pip install foxglove-sdk)") from None
    from ...ros.view import ViewServer

    if args.extra and args.extra[0] != "--ros-args":
        raise ValueError(f"unrecognized arguments: {' '.join(args.extra)} (ROS arguments "
                         "go after --ros-args)")
    def say(line: str) -> None:
        print(f"harvester-sim view: {line}", file=sys.stderr, flush=True)

    os.nice(NICENESS)
    stop = threading.Event()
    previous = {signum: signal.signal(signum, lambda *_: stop.set())
                for signum in (signal.SIGINT, signal.SIGTERM)}
    server = ViewServer(namespace=args.namespace, node=args.node, host=args.host,
                        port=args.port, args=["harvester-sim view", *args.extra], log=say)
    say(f"listening on {server.url} for {server.target}; in Foxglove open a Foxglove "
        f"WebSocket connection to {server.url}")
    try:
        server.spin(stop)
    finally:
        server.close()
        for signum, handler in previous.items():     # a caller's own handlers (pytest's)
            signal.signal(signum, handler)
    total = sum(server.forwarded.values())
    per_topic = ", ".join(f"{t} {n}" for t, n in sorted(server.forwarded.items()))
    say(f"stopped after forwarding {total} messages on {len(server.forwarded)} topics"
        + (f" ({per_topic})" if per_topic else ""))
    return 0
