"""McapLogger: the run log of the ``sim`` node, a ROS 2 profile MCAP file (issue 6).

Schemas are ``ros2msg`` definitions named ``pkg/msg/Type``, messages are CDR, every
channel carries ``offered_qos_profiles`` (see :mod:`.ros2_profile`), and a metadata
record ``harvester_sim`` holds the run configuration (values JSON-encoded), so the file is
self-describing and opens in ``ros2 bag play``, Foxglove, PlotJuggler and ``rosbags``
(channel ``topic_type_hash`` and the ``rosbag2`` record as rosbag2 writes them).

Nothing is lost and the caller never waits on the disk: ``write`` only queues the
serialized message; a background thread moves the queue into the MCAP writer and closes a
chunk, flushes and fsyncs twice per ``flush_interval``, so after a kill -9 or power loss
the file reads back up to at most ``flush_interval`` before the end. ``close`` writes the
summary and index. A failing disk (OSError, e.g. ENOSPC) sets ``error`` and stops logging;
it never raises into the simulation.
"""
from __future__ import annotations

import collections
import json
import os
import threading
from pathlib import Path

from .cdr import serialize
from .ros2_profile import ROS_DISTRO, message_definition, qos_yaml, split_type, type_hash

METADATA_NAME = "harvester_sim"


def type_name(kind) -> str:
    """``std_msgs/msg/Float64`` of a generated rclpy message class."""
    return f"{kind.__module__.split('.')[0]}/msg/{kind.__name__}"


class McapLogger:
    """Log ROS 2 messages stamped with simulated time to ``path`` (see module doc).

    Parameters
    ----------
    path : file to create (parent folders are created).
    config : the run configuration; stored as the ``harvester_sim`` metadata record,
        each value JSON-encoded.
    flush_interval : wall seconds; data are on disk at most this long after ``write``.
    """

    def __init__(self, path, config: dict, *, flush_interval: float = 1.0):
        from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

        from .. import __version__

        if not flush_interval > 0:
            raise ValueError(f"flush_interval must be > 0, got {flush_interval!r}")
        self.path = Path(path)
        self.flush_interval = float(flush_interval)
        self.error: str | None = None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "wb")
        except OSError as exc:
            raise ValueError(f"cannot write log {self.path}: {exc.strerror or exc}") from None
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._lock = threading.Lock()          # guards the MCAP writer and the file
        self._queue: collections.deque = collections.deque()
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._closed = False
        self._stop = threading.Event()
        with self._lock:
            self._guard(self._writer.start, profile="ros2",
                        library=f"harvester_sim {__version__}; {LIBRARY_IDENTIFIER}")
            self._guard(self._writer.add_metadata, "rosbag2", {"ROS_DISTRO": ROS_DISTRO})
            self._guard(self._writer.add_metadata, METADATA_NAME,
                        {str(k): json.dumps(v, default=str) for k, v in config.items()})
        self._thread = threading.Thread(target=self._run, name="mcap-flush", daemon=True)
        self._thread.start()

    # -- writing -------------------------------------------------------------------
    def add_channel(self, topic: str, type_name: str, qos=None) -> None:
        """Declare ``topic`` of ``type_name`` (``pkg/msg/Type``) offered with ``qos``
        (an rclpy ``QoSProfile``; None = keep_last 10, reliable, volatile)."""
        package, name = split_type(type_name)
        type_name = f"{package}/msg/{name}"
        if topic in self._channels:
            return
        definition = message_definition(type_name).encode()
        with self._lock:
            if type_name not in self._schemas:
                self._schemas[type_name] = self._guard(
                    self._writer.register_schema, type_name, "ros2msg", definition) or 0
            self._channels[topic] = self._guard(
                self._writer.register_channel, topic, "cdr", self._schemas[type_name],
                {"offered_qos_profiles": qos_yaml(qos),
                 "topic_type_hash": type_hash(type_name)}) or 0

    def write(self, topic: str, msg, sim_time_ns: int) -> None:
        """Log an rclpy message instance (serialized by rclpy, cut to its exact CDR
        length: see :mod:`.cdr`); the channel is added on first use."""
        if self.error or self._closed:
            return
        if topic not in self._channels:
            self.add_channel(topic, type_name(type(msg)))
        self.write_serialized(topic, serialize(msg), sim_time_ns)

    def write_serialized(self, topic: str, data: bytes, sim_time_ns: int) -> None:
        """Log CDR bytes on an added channel; log time = publish time = ``sim_time_ns``."""
        if self.error or self._closed:
            return
        try:
            channel = self._channels[topic]
        except KeyError:
            raise ValueError(f"topic {topic!r} has no channel: call add_channel first") from None
        self._queue.append((channel, int(sim_time_ns), bytes(data)))

    def flush(self) -> None:
        """Move everything queued to disk now (one chunk), fsync'd."""
        with self._lock:
            self._drain()
            if self.error is None:
                self._guard(self._writer.flush)
                self._guard(os.fsync, self._file.fileno())

    def close(self) -> None:
        """Write the remaining messages, the summary and the index; close the file."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        self._thread.join()
        with self._lock:
            self._drain()
            if self.error is None:
                self._guard(self._writer.finish)
                self._guard(self._file.flush)
                self._guard(os.fsync, self._file.fileno())
            try:
                self._file.close()
            except OSError:
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- internals -------------------------------------------------------------------
    def _guard(self, fn, *args, **kwargs):
        """Call ``fn``; an OSError stops logging (``error`` set) instead of raising."""
        if self.error is not None:
            return None
        try:
            return fn(*args, **kwargs)
        except OSError as exc:
            self.error = f"logging stopped, cannot write {self.path}: {exc.strerror or exc}"
            self._queue.clear()
            return None

    def _drain(self) -> None:
        while self._queue and self.error is None:
            channel, t, data = self._queue.popleft()
            seq = self._sequence.get(channel, 0)
            self._sequence[channel] = seq + 1
            self._guard(self._writer.add_message, channel, log_time=t, data=data,
                        publish_time=t, sequence=seq)

    def _run(self) -> None:
        # twice per interval: data are on disk at most flush_interval after write()
        while not self._stop.wait(self.flush_interval / 2):
            if self._queue:
                self.flush()
            if self.error is not None:
                return
