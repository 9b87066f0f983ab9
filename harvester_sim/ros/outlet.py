"""A publisher as the tick uses it: ready CDR bytes out, the topic name at hand.

rclpy's ``Publisher.publish`` checks the message's type and enters the publisher's
handle at every call, and ``Publisher.topic_name`` asks rcl at every read; the node
publishes a few hundred ready messages a second from one thread and owns its publishers
for its lifetime, so an :class:`Outlet` does each once. ``listeners()`` counts the
subscriptions matched now: the samples go out only where one listens (a volatile topic
delivers nothing to a subscription that has not matched yet).
"""
from __future__ import annotations

from typing import Callable, NamedTuple


class Outlet(NamedTuple):
    """``publish(data)`` sends CDR bytes on ``topic`` (the fully qualified name) to the
    ``listeners()`` subscriptions matched."""

    publish: Callable[[bytes], None]
    topic: str
    listeners: Callable[[], int]


def outlet(pub) -> Outlet:
    """The :class:`Outlet` of rclpy publisher ``pub``."""
    return Outlet(pub.handle.publish_raw, pub.topic_name, pub.handle.get_subscription_count)
