"""McapLogger: the run log of the ``sim`` node, a ROS 2 profile MCAP file.

Schemas are ``ros2msg`` definitions named ``pkg/msg/Type``, messages are CDR with zeroed
alignment padding, every channel carries ``offered_qos_profiles`` and ``topic_type_hash``,
and the ``rosbag2`` metadata record carries the bag's ``serialized_metadata`` (all as
rosbag2 writes them: :mod:`.ros2_profile`); a metadata record ``harvester_sim`` holds
the run configuration (values JSON-encoded), so the file is self-describing.

Where the log goes (:func:`log_files`): a ``path`` ending in ``.mcap`` is that one file; any
other ``path`` is a rosbag2 bag folder, ``path/<name>_0.mcap`` with ``<name>`` the folder's
name, and ``metadata.yaml`` written on close (``ros2 bag info/play path`` read the folder,
``ros2 bag reindex path`` rebuilds its metadata.yaml). Nothing is overwritten: an
existing file or bag folder is refused. The folder that holds the log is created if its
own parent exists (``runs/`` in a working directory); a path whose grandparent is
missing is refused as a typo.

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
import stat
import threading
from pathlib import Path

from .cdr import serialize
from .ros2_profile import (
    ROS_DISTRO,
    bag_metadata,
    message_definition,
    metadata_yaml,
    qos_profile_dict,
    qos_yaml,
    split_type,
    type_hash,
)

METADATA_NAME = "harvester_sim"
SUFFIX = ".mcap"
BAG_METADATA_FILE = "metadata.yaml"


def type_name(kind) -> str:
    """``std_msgs/msg/Float64`` of a generated rclpy message class."""
    return f"{kind.__module__.split('.')[0]}/msg/{kind.__name__}"


def log_files(path) -> tuple[Path, Path | None]:
    """(the MCAP file, the bag folder or None) that ``path`` names (see module doc)."""
    path = Path(path)
    if path.name.endswith(SUFFIX):
        return path, None
    return path / f"{path.name}_0{SUFFIX}", path


def _prepare(path: Path) -> tuple[Path, Path | None]:
    """Check where the log goes and create its folders; ValueError (one line) if it
    cannot or must not be written there."""
    if not str(path) or not path.name:
        raise ValueError(f"cannot write log {str(path)!r}: not a file or folder name")
    file, bag = log_files(path)
    entry = bag or file                      # what the log adds to its folder
    home = entry.parent
    if not home.is_dir():
        if home.exists():
            raise ValueError(f"cannot write log {path}: {home} is not a folder")
        if not home.parent.is_dir():
            raise ValueError(f"cannot write log {path}: folder {home.parent} does not exist")
    if bag is not None and bag.exists():
        raise ValueError(f"log {path} exists already (a new log needs a new name)")
    if bag is None and file.exists():
        mode = file.stat().st_mode
        if stat.S_ISDIR(mode):
            raise ValueError(f"cannot write log {path}: it is a folder (a bag folder is "
                             f"named without {SUFFIX})")
        if stat.S_ISREG(mode):
            raise ValueError(f"log {path} exists already (a new log needs a new name)")
    try:
        home.mkdir(exist_ok=True)
        if bag is not None:
            bag.mkdir()
    except OSError as exc:
        raise ValueError(f"cannot write log {path}: {exc.strerror or exc}") from None
    return file, bag


class McapLogger:
    """Log ROS 2 messages stamped with simulated time to ``path`` (see module doc).

    Parameters
    ----------
    path : the MCAP file (``*.mcap``) or the bag folder to create.
    config : the run configuration; stored as the ``harvester_sim`` metadata record,
        each value JSON-encoded.
    flush_interval : wall seconds; data are on disk at most this long after ``write``.

    Raises ValueError (one line) when the log cannot be written there, or when the
    Python package ``mcap`` is missing.
    """

    def __init__(self, path, config: dict, *, flush_interval: float = 1.0):
        try:
            from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer
        except ImportError:
            raise ValueError("MCAP logging needs the Python package mcap (pip install mcap "
                             "mcap-ros2-support); an empty log_path runs without a log") from None

        from .. import __version__

        if not flush_interval > 0:
            raise ValueError(f"flush_interval must be > 0, got {flush_interval!r}")
        self.path, self.bag = _prepare(Path(path))
        self.flush_interval = float(flush_interval)
        self.error: str | None = None
        try:
            self._file = open(self.path, "wb")
        except OSError as exc:
            if self.bag is not None:
                self.bag.rmdir()
            raise ValueError(f"cannot write log {self.path}: {exc.strerror or exc}") from None
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._lock = threading.Lock()          # guards the MCAP writer and the file
        self._queue: collections.deque = collections.deque()
        self._channels: dict[str, int] = {}
        self._topics: dict[str, tuple] = {}    # topic -> (type, qos profile, type hash)
        self._schemas: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._span: list[int] | None = None   # first and last log time written
        self._closed = False
        self._stop = threading.Event()
        with self._lock:
            self._guard(self._writer.start, profile="ros2",
                        library=f"harvester_sim {__version__}; {LIBRARY_IDENTIFIER}")
            self._write_bag_metadata()         # read back from a file cut short, too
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
        profile, digest = qos_profile_dict(qos), type_hash(type_name)
        with self._lock:
            if type_name not in self._schemas:
                self._schemas[type_name] = self._guard(
                    self._writer.register_schema, type_name, "ros2msg", definition) or 0
            self._channels[topic] = self._guard(
                self._writer.register_channel, topic, "cdr", self._schemas[type_name],
                {"offered_qos_profiles": qos_yaml(qos), "topic_type_hash": digest}) or 0
            self._topics[topic] = (type_name, profile, digest)

    def write(self, topic: str, msg, sim_time_ns: int) -> None:
        """Log an rclpy message instance (serialized by rclpy, cut to its exact CDR
        length, padding zeroed: see :mod:`.cdr`); the channel is added on first use."""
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

    @property
    def backlog(self) -> int:
        """Messages queued by ``write`` and not yet in the MCAP writer."""
        return len(self._queue)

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
                self._write_bag_metadata()
                self._guard(self._writer.finish)
                self._guard(self._file.flush)
                self._guard(os.fsync, self._file.fileno())
            try:
                self._file.close()
            except OSError:
                pass
            if self.bag is not None and self.error is None:
                self._guard(self._write_metadata_file)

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
            self._stop_logging(exc)
            return None

    def _stop_logging(self, exc: OSError) -> None:
        self.error = f"logging stopped, cannot write {self.path}: {exc.strerror or exc}"
        self._queue.clear()

    def metadata(self) -> dict:
        """rosbag2's BagMetadata of what has been written so far."""
        topics = [(topic, kind, qos, digest, self._sequence.get(self._channels[topic], 0))
                  for topic, (kind, qos, digest) in self._topics.items()]
        span = self._span or (None, None)
        return bag_metadata(self.path.name, topics, *span)

    def _write_bag_metadata(self) -> None:
        # as rosbag2 does: once at the start, once with the final counts before the summary
        self._guard(self._writer.add_metadata, "rosbag2",
                    {"serialized_metadata": metadata_yaml(self.metadata()),
                     "ROS_DISTRO": ROS_DISTRO})

    def _write_metadata_file(self) -> None:
        target = self.bag / BAG_METADATA_FILE
        partial = target.with_name(BAG_METADATA_FILE + ".partial")
        partial.write_text(metadata_yaml(self.metadata(), bag_file=True), encoding="utf-8")
        os.replace(partial, target)

    def _drain(self) -> None:
        # the writer thread's loop, a few hundred thousand messages a second flat out:
        # its names are local, one guard covers it
        queue, sequence, add = self._queue, self._sequence, self._writer.add_message
        if self.error is not None or not queue:
            return
        span = self._span = self._span or [queue[0][1]] * 2
        try:
            while queue:
                channel, t, data = queue.popleft()
                seq = sequence.get(channel, 0)
                sequence[channel] = seq + 1
                if t < span[0]:
                    span[0] = t
                elif t > span[1]:
                    span[1] = t
                add(channel, t, data, t, seq)
        except OSError as exc:
            self._stop_logging(exc)

    def _run(self) -> None:
        # twice per interval: data are on disk at most flush_interval after write()
        while not self._stop.wait(self.flush_interval / 2):
            if self._queue:
                self.flush()
            if self.error is not None:
                return
