"""A publisher as the tick uses it: ready CDR bytes out, the topic name at hand.

rclpy's ``Publisher.publish`` checks the message's type and enters the publisher's
handle at every call, and ``Publisher.topic_name`` asks rcl at every read; the node
publishes a few hundred ready messages a second from one thread and owns its publishers
for its lifetime, so an :class:`Outlet` does each once.
"""
from __future__ import annotations

from typing import Callable, NamedTuple


class Outlet(NamedTuple):
    """``publish(data)`` sends CDR bytes on ``topic`` (the fully qualified name)."""

    publish: Callable[[bytes], None]
    topic: str


def outlet(pub) -> Outlet:
    """The :class:`Outlet` of rclpy publisher ``pub``."""
    return Outlet(pub.handle.publish_raw, pub.topic_name)
