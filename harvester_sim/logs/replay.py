"""Replaying a run log onto ROS 2 topics, without rosbag2.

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
same thing; nor is a payload that does not deserialise as its type to exactly its own
length (``Plan.invalid`` counts them per topic). Remaps may merge topics of one type, never
put two types on one topic.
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
    output topic, its type, QoS YAML and count; ``skipped`` {topic: reason}, ``invalid``
    {topic: payloads left out because they do not deserialise as its type}."""

    messages: list
    topics: dict
    skipped: dict = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0
    invalid: dict = field(default_factory=dict)


RATE_MAX = 1e4               # playback speed factor
CLOCK_MAX = 1e4              # /clock frequency [Hz]
WAIT_MAX = 3600.0            # seconds to wait for subscribers


def _number(name: str, value, low: float, high: float, *, low_open: bool = False) -> float:
    """``value`` as a finite float in [low, high] (or (low, high]); ValueError (one line)."""
    x = float(value)
    inside = (low < x if low_open else low <= x) and x <= high
    if not (math.isfinite(x) and inside):
        bound = (f"in {'(' if low_open else '['}{low:g}, {high:g}]" if math.isfinite(high)
                 else f"{'>' if low_open else '>='} {low:g}")
        raise ValueError(f"{name} must be a finite number {bound}, got {value!r}")
    return x


def topic_name(name: str, what: str) -> str:
    """``name`` made absolute and checked as a ROS 2 topic name; ValueError (one line)."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_full_topic_name import validate_full_topic_name

    full = name if name.startswith("/") else "/" + name
    try:
        validate_full_topic_name(full)
    except InvalidTopicNameException as exc:
        reason = str(exc).splitlines()[0].removeprefix("Invalid topic name: ").rstrip(":")
        raise ValueError(f"{what} {name!r} is not a valid topic name: {reason}") from None
    return full


def parse_remaps(remaps) -> dict:
    """``["old:=new", ...]`` -> {"/old": "/new"}, both checked as topic names."""
    out = {}
    for item in remaps or ():
        old, sep, new = item.partition(":=")
        if not sep or not old or not new:
            raise ValueError(f"--remap takes old:=new, got {item!r}")
        out[topic_name(old, "--remap")] = topic_name(new, "--remap")
    return out


def _payload_check(type_name: str):
    """check(data) -> True when ``data`` deserialises as ``type_name`` to exactly its
    own length (CDR data may be padded to a multiple of 4 by DDS)."""
    from rclpy.serialization import deserialize_message

    from .cdr import cdr_length

    cls = _local_class(type_name)

    def check(data: bytes) -> bool:
        try:
            n = cdr_length(deserialize_message(data, cls))
        except Exception:  # noqa: BLE001 -- rmw's own deserialisation error
            return False
        return len(data) in (n, (n + 3) // 4 * 4)
    return check


def plan(log: Log, *, start: float = 0.0, duration: float | None = None, topics=None,
         remap: dict | None = None, exclude=()) -> Plan:
    """Select the messages to play; ValueError (one line) when nothing can be played or
    an option contradicts the log."""
    _number("--start", start, 0.0, math.inf)
    if duration is not None:
        _number("--duration", duration, 0.0, math.inf, low_open=True)
    if not log.messages:
        raise ValueError(f"{log.path}: no readable message"
                         + (f" ({log.truncated})" if log.truncated else ""))
    channels = log.topic_channels()
    names = [t for t in channels if t not in exclude]
    if topics:
        for pattern in topics:
            if not any(c in pattern for c in "*?["):
                topic_name(pattern, "--topics")
        chosen = [t for t in names if any(t == p or fnmatch.fnmatchcase(t, p) for p in topics)]
        if not chosen:
            raise ValueError(f"no logged topic matches {' '.join(topics)} "
                             f"(the log has {', '.join(sorted(channels))})")
        names = chosen
    remap = remap or {}
    unknown = sorted(set(remap) - set(channels))
    if unknown:
        raise ValueError(f"--remap {unknown[0]}: not a logged topic "
                         f"(the log has {', '.join(sorted(channels))})")
    out_topics, skipped, by_channel, checks = {}, {}, {}, {}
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
        if name in out_topics and out_topics[name]["type"] != schema.name:
            raise ValueError(f"--remap would publish {out_topics[name]['type']} "
                             f"({out_topics[name]['from']}) and {schema.name} ({topic}) "
                             f"on one topic {name}")
        out_topics.setdefault(name, {"type": schema.name,
                                     "qos": channel.metadata.get("offered_qos_profiles", ""),
                                     "count": 0, "from": topic})
        by_channel[channel.id] = name
        checks[channel.id] = _payload_check(schema.name)
    if not out_topics:
        reasons = "; ".join(f"{t}: {r}" for t, r in skipped.items())
        raise ValueError(f"{log.path}: nothing can be played ({reasons})")
    first = log.time_range()[0]
    lo = first + round(start * 1e9)
    hi = None if duration is None else lo + round(duration * 1e9)
    messages, invalid = [], {}
    for channel_id, t, _, data in log.select():
        name = by_channel.get(channel_id)
        if name is None or t < lo or (hi is not None and t >= hi):
            continue
        if not checks[channel_id](data):
            topic = log.channels[channel_id].topic
            invalid[topic] = invalid.get(topic, 0) + 1
            continue
        messages.append((name, t, data))
        out_topics[name]["count"] += 1
    if not messages:
        bad = "".join(f"; {n} messages on {t} do not deserialise as "
                      f"{log.type_of(t)}" for t, n in invalid.items())
        raise ValueError(f"{log.path}: no playable message of the selected topics between "
                         f"{start:g} s and {'the end' if hi is None else f'{start + duration:g} s'}"
                         + bad)
    return Plan(messages, out_topics, skipped, messages[0][1], messages[-1][1], invalid)


def check_options(rate: float, clock: float | None, wait: float = 0.0) -> None:
    """``rate`` in [0, RATE_MAX], ``clock`` in (0, CLOCK_MAX] Hz, ``wait`` in
    [0, WAIT_MAX] s; ValueError (one line)."""
    _number("--rate", rate, 0.0, RATE_MAX)
    if clock is not None:
        _number("--clock frequency", clock, 0.0, CLOCK_MAX, low_open=True)
    _number("--wait", wait, 0.0, WAIT_MAX)


def play(p: Plan, *, rate: float = 1.0, loop: bool = False, clock: float | None = None,
         wait: float = 2.0, progress=None, node_name: str = "harvester_sim_replay",
         args=None) -> dict:
    """Publish the plan. ``clock``: /clock frequency in wall Hz (None: no clock);
    ``wait``: seconds to wait for every topic to have a subscriber before starting;
    ``progress(done, total)`` called a few times per second. Ctrl-C stops cleanly
    (``interrupted`` in the returned statistics); ``unmatched`` lists the topics without a
    subscriber when playing started, ``unacknowledged`` those whose reliable subscribers
    did not acknowledge every message within ACK_TIMEOUT."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import HistoryPolicy
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock

    from .ros2_profile import qos_from_yaml

    check_options(rate, clock, wait)
    context = rclpy.Context()
    rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
    stats = {"published": 0, "loops": 0, "interrupted": False, "wall_s": 0.0,
             "topics": {name: 0 for name in p.topics}, "unacknowledged": [], "unmatched": []}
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
        stats["unmatched"] = [name for name, pub in pubs.items()
                              if pub.get_subscription_count() == 0]
        if len(stats["unmatched"]) < len(pubs):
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
