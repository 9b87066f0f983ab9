"""Replaying a run log onto ROS 2 topics, without rosbag2 (issue 9).

Every logged message is republished from its serialized CDR bytes (no decoding) on its
topic (optionally remapped), with the QoS it was offered with (``offered_qos_profiles``),
at its logged simulated-time spacing divided by ``rate`` (0: back to back, with keep-all
history so that reliable DDS holds each sample until the subscribers acknowledge it: as
fast as they take). Before it exits the player waits until every reliable subscriber has
acknowledged every message: a sample lost in transit during a burst is only resent after
the writer's next heartbeat (Fast DDS: every 3 s), and destroying the writer earlier
would drop it for good. Topics not acknowledged within ``ACK_TIMEOUT`` are reported
(``unacknowledged``), never passed off as delivered. ``clock`` publishes /clock with the
log's simulated time, so subscribers with ``use_sim_time`` see the run's own time. A
truncated log plays up to its last complete chunk. A topic whose logged definition differs
from the local one (another message version) is not played: the bytes would not mean the
same thing.
"""
from __future__ import annotations

import fnmatch
import importlib
import math
import re
import time
from dataclasses import dataclass, field

from .reader import Log
from .ros2_profile import message_definition, split_type

CLOCK_TOPIC = "/clock"
MATCH_SETTLE = 0.5            # s after the first match before playing
ACK_TIMEOUT = 30.0            # s for the subscribers to acknowledge the last messages:
                              # several heartbeat periods of repair (one or two seen)


def _normalised(definition: str) -> str:
    """A definition without comments and blank lines: what decides the CDR layout."""
    lines = (re.sub(r"#.*", "", line).strip() for line in definition.splitlines())
    return "\n".join(re.sub(r"\s+", " ", line) for line in lines if line)


def _local_class(type_name: str):
    package, name = split_type(type_name)
    return getattr(importlib.import_module(f"{package}.msg"), name)


@dataclass
class Plan:
    """What will be played: messages ``(publisher key, log_time_ns, data)`` and, per
    output topic, its type, QoS YAML and count; ``skipped`` {topic: reason}."""

    messages: list
    topics: dict
    skipped: dict = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0


def parse_remaps(remaps) -> dict:
    out = {}
    for item in remaps or ():
        old, sep, new = item.partition(":=")
        if not sep or not old or not new:
            raise ValueError(f"--remap takes old:=new, got {item!r}")
        out[old if old.startswith("/") else "/" + old] = new if new.startswith("/") else "/" + new
    return out


def plan(log: Log, *, start: float = 0.0, duration: float | None = None, topics=None,
         remap: dict | None = None, exclude=()) -> Plan:
    """Select the messages to play; ValueError (one line) when nothing can be played."""
    if start < 0 or (duration is not None and duration <= 0):
        raise ValueError("--start must be >= 0 and --duration > 0")
    if not log.messages:
        raise ValueError(f"{log.path}: no readable message"
                         + (f" ({log.truncated})" if log.truncated else ""))
    channels = log.topic_channels()
    names = [t for t in channels if t not in exclude]
    if topics:
        chosen = [t for t in names if any(t == p or fnmatch.fnmatchcase(t, p) for p in topics)]
        if not chosen:
            raise ValueError(f"no logged topic matches {' '.join(topics)} "
                             f"(the log has {', '.join(sorted(channels))})")
        names = chosen
    remap = remap or {}
    out_topics, skipped, by_channel = {}, {}, {}
    for topic in names:
        channel = channels[topic]
        schema = log.schemas.get(channel.schema_id)
        if schema is None or channel.message_encoding != "cdr" or schema.encoding != "ros2msg":
            skipped[topic] = "not a ROS 2 cdr/ros2msg channel"
            continue
        try:
            _local_class(schema.name)
            local = message_definition(schema.name)
        except (ImportError, AttributeError, ValueError):
            skipped[topic] = f"{schema.name} is not installed here"
            continue
        if _normalised(local) != _normalised(schema.data.decode(errors="replace")):
            skipped[topic] = f"logged {schema.name} differs from the installed definition"
            continue
        name = remap.get(topic, topic)
        out_topics[name] = {"type": schema.name,
                            "qos": channel.metadata.get("offered_qos_profiles", ""),
                            "count": 0, "from": topic}
        by_channel[channel.id] = name
    if not out_topics:
        reasons = "; ".join(f"{t}: {r}" for t, r in skipped.items())
        raise ValueError(f"{log.path}: nothing can be played ({reasons})")
    first = log.time_range()[0]
    lo = first + round(start * 1e9)
    hi = None if duration is None else lo + round(duration * 1e9)
    messages = []
    for channel_id, t, _, data in log.select():
        name = by_channel.get(channel_id)
        if name is not None and t >= lo and (hi is None or t < hi):
            messages.append((name, t, data))
            out_topics[name]["count"] += 1
    if not messages:
        raise ValueError(f"{log.path}: no message of the selected topics between "
                         f"{start:g} s and {'the end' if hi is None else f'{start + duration:g} s'}")
    return Plan(messages, out_topics, skipped, messages[0][1], messages[-1][1])


def check_options(rate: float, clock: float | None) -> None:
    if not rate >= 0:
        raise ValueError(f"--rate must be >= 0, got {rate:g}")
    if clock is not None and not clock > 0:
        raise ValueError(f"--clock frequency must be > 0, got {clock:g}")


def play(p: Plan, *, rate: float = 1.0, loop: bool = False, clock: float | None = None,
         wait: float = 2.0, progress=None, node_name: str = "harvester_sim_replay",
         args=None) -> dict:
    """Publish the plan. ``clock``: /clock frequency in wall Hz (None: no clock);
    ``wait``: seconds to wait for every topic to have a subscriber before starting;
    ``progress(done, total)`` called a few times per second. Ctrl-C stops cleanly
    (``interrupted`` in the returned statistics); ``unacknowledged`` lists the topics
    whose reliable subscribers did not acknowledge every message within ACK_TIMEOUT."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import HistoryPolicy
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock

    from .ros2_profile import qos_from_yaml

    check_options(rate, clock)
    context = rclpy.Context()
    rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
    stats = {"published": 0, "loops": 0, "interrupted": False, "wall_s": 0.0,
             "topics": {name: 0 for name in p.topics}, "unacknowledged": []}
    node = None
    try:
        node = rclpy.create_node(node_name, context=context)
        pubs = {}
        for name, info in p.topics.items():
            qos = qos_from_yaml(info["qos"])
            if rate == 0:      # keep every sample until acknowledged: DDS paces the burst
                qos.history = HistoryPolicy.KEEP_ALL
            pubs[name] = node.create_publisher(_local_class(info["type"]), name, qos)
        clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, 10) if clock else None
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline and any(
                pub.get_subscription_count() == 0 for pub in pubs.values()):
            time.sleep(0.02)
        if any(pub.get_subscription_count() for pub in pubs.values()):
            # our side has matched; give the subscribers' side time to match us too,
            # or a reader may drop the first samples of an unknown writer
            time.sleep(min(wait, MATCH_SETTLE))
        total = len(p.messages)
        period = 1.0 / clock if clock else None
        begin = time.monotonic()
        last_progress = 0.0
        last_clock = -math.inf

        def publish_clock(sim_ns: int) -> None:
            nonlocal last_clock
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(int(sim_ns), 1_000_000_000)
            clock_pub.publish(msg)
            last_clock = time.monotonic()

        while True:
            wall0 = time.monotonic()
            for i, (name, t, data) in enumerate(p.messages):
                if rate > 0:
                    target = wall0 + (t - p.start_ns) * 1e-9 / rate
                    while (delay := target - (now := time.monotonic())) > 0:
                        if period is not None and now - last_clock >= period:
                            # between messages the clock runs on at the playback rate
                            publish_clock(p.start_ns + (now - wall0) * rate * 1e9)
                        time.sleep(min(delay, 0.05, period or 0.05))
                if period is not None and time.monotonic() - last_clock >= period:
                    publish_clock(t)
                pubs[name].publish(data)
                stats["published"] += 1
                stats["topics"][name] += 1
                now = time.monotonic()
                if progress is not None and now - last_progress >= 0.2:
                    progress(i + 1, total)
                    last_progress = now
            if period is not None:
                publish_clock(p.end_ns)          # the clock ends at the last logged time
            stats["loops"] += 1
            if progress is not None:
                progress(total, total)
            if not loop:
                break
        acked_by = time.monotonic() + ACK_TIMEOUT   # let reliable subscribers get the tail
        for name, pub in pubs.items():
            left = max(acked_by - time.monotonic(), 0.0)
            if not pub.wait_for_all_acked(Duration(nanoseconds=round(left * 1e9))):
                stats["unacknowledged"].append(name)
        stats["wall_s"] = time.monotonic() - begin
    except KeyboardInterrupt:
        stats["interrupted"] = True
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    return stats
