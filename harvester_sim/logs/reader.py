"""Reading a run log back (issue 6): every message, its channel and the run config.

Reads sequentially, so a file cut short by kill -9 or power loss is read up to its last
complete chunk (``Log.truncated`` says where it ended); a complete file ends with its
footer (``Log.complete``). Decoding uses the ``ros2msg`` schemas stored in the file
(``mcap_ros2``), so the offline tools work without a ROS installation.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from .writer import METADATA_NAME

MCAP_MAGIC = b"\x89MCAP0\r\n"


@dataclass
class Log:
    """The readable content of one MCAP log.

    ``messages`` are ``(channel_id, log_time_ns, sequence, data)`` in file order (our
    writer writes in simulated-time order), of the topics asked for; ``counts`` channel
    id -> (count, first, last log time) of all; ``channels`` map id -> mcap Channel,
    ``schemas`` id -> mcap Schema; ``metadata`` name -> {key: value}.
    """

    path: Path
    profile: str = ""
    library: str = ""
    schemas: dict = field(default_factory=dict)
    channels: dict = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)
    messages: list = field(default_factory=list)
    counts: dict = field(default_factory=dict)
    complete: bool = False
    truncated: str | None = None
    size: int = 0

    @property
    def config(self) -> dict:
        """The run configuration of the ``harvester_sim`` metadata record (decoded)."""
        out = {}
        for key, value in self.metadata.get(METADATA_NAME, {}).items():
            try:
                out[key] = json.loads(value)
            except ValueError:
                out[key] = value
        return out

    def topic_channels(self) -> dict:
        return {c.topic: c for c in self.channels.values()}

    def type_of(self, topic: str) -> str:
        channel = self.topic_channels()[topic]
        return self.schemas[channel.schema_id].name

    def topics(self) -> dict:
        """topic -> {"type", "count", "first_ns", "last_ns"} over every readable message
        (kept in ``messages`` or not)."""
        out = {}
        for c in self.channels.values():
            count, first, last = self.counts.get(c.id, (0, None, None))
            out[c.topic] = {"type": self.schemas[c.schema_id].name
                            if c.schema_id in self.schemas else "",
                            "count": count, "first_ns": first, "last_ns": last}
        return out

    def time_range(self) -> tuple[int, int] | None:
        """(first, last) log time over every readable message."""
        spans = [(first, last) for _, first, last in self.counts.values()]
        if not spans:
            return None
        return min(s[0] for s in spans), max(s[1] for s in spans)

    def select(self, topics=None) -> list:
        """Messages (in log-time order, stable) on ``topics`` (None = all)."""
        wanted = None
        if topics is not None:
            wanted = {c.id for c in self.channels.values() if c.topic in set(topics)}
        chosen = [m for m in self.messages if wanted is None or m[0] in wanted]
        return sorted(chosen, key=lambda m: m[1])

    def decode(self, topic: str) -> list:
        """``[(log_time_ns, message)]`` of ``topic``, decoded with the stored schema."""
        from mcap_ros2._dynamic import generate_dynamic

        channel = self.topic_channels().get(topic)
        if channel is None:
            raise ValueError(f"{self.path}: no topic {topic}")
        schema = self.schemas.get(channel.schema_id)
        if schema is None or schema.encoding != "ros2msg" or channel.message_encoding != "cdr":
            raise ValueError(f"{self.path}: topic {topic} is not ros2msg/cdr")
        decoder = generate_dynamic(schema.name, schema.data.decode())[schema.name]
        out = []
        for m in self.select([topic]):
            try:
                out.append((m[1], decoder(m[3])))
            except Exception as exc:  # a message the stored schema does not describe
                raise ValueError(f"{self.path}: cannot decode a {schema.name} message on "
                                 f"{topic}: {exc}") from None
        return out


def read_log(path, topics=None) -> Log:
    """Read every readable record of the MCAP file ``path``, keeping the messages of
    ``topics`` (None = all; the others are only counted).

    Raises ValueError (one line) if the file is missing or not MCAP. A truncated file is
    not an error: its readable part is returned with ``truncated`` set.
    """
    from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk

    path = Path(path)
    try:
        size = os.path.getsize(path)
        stream = open(path, "rb")
    except OSError as exc:
        raise ValueError(f"cannot read {path}: {exc.strerror or exc}") from None
    log = Log(path=path, size=size)
    with stream:
        if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise ValueError(f"{path} is not an MCAP file")
        stream.seek(0)
        reader = StreamReader(stream, emit_chunks=True, validate_crcs=True)
        good = len(MCAP_MAGIC)
        wanted = None if topics is None else set(topics)
        keep = None if topics is None else set()

        def take(record):
            if isinstance(record, Header):
                log.profile, log.library = record.profile, record.library
            elif isinstance(record, Schema):
                log.schemas[record.id] = record
            elif isinstance(record, Channel):
                log.channels[record.id] = record
                if keep is not None and record.topic in wanted:
                    keep.add(record.id)
            elif isinstance(record, Message):
                cid, t = record.channel_id, record.log_time
                count, first, last = log.counts.get(cid, (0, t, t))
                log.counts[cid] = (count + 1, min(first, t), max(last, t))
                if keep is None or cid in keep:
                    log.messages.append((cid, t, record.sequence, record.data))
            elif isinstance(record, Metadata):
                log.metadata[record.name] = dict(record.metadata)

        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    inner = breakup_chunk(record, validate_crc=True)   # whole chunk or none
                    for r in inner:
                        take(r)
                else:
                    take(record)
                good = stream.tell()
                if isinstance(record, Footer):
                    log.complete = True
        except Exception as exc:  # noqa: BLE001 -- any damage ends the readable part
            if not log.complete:
                log.truncated = (f"ended at byte {good} of {size} "
                                 f"({type(exc).__name__ or 'damaged record'})")
        if not log.complete and log.truncated is None:
            log.truncated = f"ended at byte {good} of {size} (no footer)"
    if log.profile not in ("ros2", "") and not log.counts:
        raise ValueError(f"{path}: MCAP profile {log.profile!r} is not ros2")
    return log
