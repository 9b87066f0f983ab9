"""Reading a run log back: every message, its channel and the run config.

Reads sequentially, so a file cut short by kill -9 or power loss is read up to its last
complete chunk (``Log.truncated`` says where it ended). A file is ``complete`` only when
it ends exactly with its footer and closing magic, its summary passes its CRC and the
summary's statistics agree with the messages read; anything else is reported in
``truncated``. A bag folder (``metadata.yaml`` and/or ``<name>_0.mcap``) stands for its
one MCAP file. Decoding uses the ``ros2msg`` schemas stored in the file
(``mcap_ros2``), so the offline tools work without a ROS installation.
"""
from __future__ import annotations

import json
import os
import re
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from .writer import BAG_METADATA_FILE, METADATA_NAME, SUFFIX

MCAP_MAGIC = b"\x89MCAP0\r\n"
_FOOTER_TAIL = 4 + len(MCAP_MAGIC)    # summary_crc and the closing magic, after the CRC'd bytes
_BAG_FILE = re.compile(r".+_(\d+)\.mcap$")   # rosbag2's storage file names in a bag folder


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
        """{topic: channel} of the log."""
        return {c.topic: c for c in self.channels.values()}

    def type_of(self, topic: str) -> str:
        """The message type name of ``topic``."""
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

    def decoder(self, topic: str):
        """The function decoding a CDR payload of ``topic`` with the stored schema."""
        from mcap_ros2.decoder import DecoderFactory

        channel = self.topic_channels().get(topic)
        if channel is None:
            raise ValueError(f"{self.path}: no topic {topic}")
        schema = self.schemas.get(channel.schema_id)
        decode = None
        if schema is not None:
            try:
                decode = DecoderFactory().decoder_for(channel.message_encoding, schema)
            except Exception as exc:  # noqa: BLE001 -- a schema mcap_ros2 cannot parse
                raise ValueError(f"{self.path}: the {schema.name} schema of {topic} does not "
                                 f"parse: {exc}") from None
        if decode is None:
            raise ValueError(f"{self.path}: topic {topic} is not ros2msg/cdr")
        return decode

    def decode(self, topic: str) -> list:
        """``[(log_time_ns, message)]`` of ``topic``, decoded with the stored schema."""
        decode = self.decoder(topic)
        out = []
        for m in self.select([topic]):
            try:
                out.append((m[1], decode(m[3])))
            except Exception as exc:  # noqa: BLE001 -- a message the schema does not describe
                raise ValueError(f"{self.path}: cannot decode a {self.type_of(topic)} message "
                                 f"on {topic}: {exc}") from None
        return out


def yaml_error(path, exc) -> str:
    """One line for a YAML parser's error ``exc`` in ``path``: the file, the line and
    column (1-based) of the problem, and the problem (the parser's own message spans
    several lines, with a picture of the context)."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    where = f", line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None) or str(exc).strip().splitlines()[0]
    context = getattr(exc, "context", None)
    return f"{path}{where}: broken YAML: {problem}" + (f" ({context})" if context else "")


def resolve(path) -> Path:
    """The MCAP file ``path`` names: itself, or the one storage file of a bag folder
    (from its metadata.yaml, else its ``<name>_<n>.mcap`` file). ValueError (one line)."""
    path = Path(path)
    if not path.is_dir():
        return path
    names = []
    meta = path / BAG_METADATA_FILE
    if meta.is_file():
        import yaml
        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))
        except yaml.YAMLError as exc:
            raise ValueError(yaml_error(meta, exc)) from None
        except (OSError, ValueError) as exc:
            raise ValueError(f"cannot read {meta}: {getattr(exc, 'strerror', None) or exc}") \
                from None
        try:
            names = list(info["rosbag2_bagfile_information"]["relative_file_paths"])
        except (KeyError, TypeError) as exc:
            raise ValueError(f"{meta}: not a rosbag2 metadata file (no "
                             f"rosbag2_bagfile_information.relative_file_paths: "
                             f"{type(exc).__name__} {exc})") from None
    if not names:
        names = sorted((p.name for p in path.iterdir() if _BAG_FILE.match(p.name)),
                       key=lambda n: int(_BAG_FILE.match(n).group(1)))
    if not names:
        raise ValueError(f"{path} is a folder without an MCAP log (<name>_0{SUFFIX})")
    if len(names) > 1:
        raise ValueError(f"{path} holds a bag split into {len(names)} files; name one of "
                         f"them ({', '.join(names)})")
    return path / Path(names[0]).name


def _summary_problem(stream, footer, size: int, log: Log, statistics) -> str | None:
    """Why the summary of a file that ends with footer and magic does not check out."""
    footer_start = size - len(MCAP_MAGIC) - (1 + 8 + 8 + 8 + 4)
    if footer.summary_crc:
        start = footer.summary_start or footer_start
        stream.seek(start)
        crc = zlib.crc32(stream.read(size - _FOOTER_TAIL - start))
        if crc != footer.summary_crc:
            return "fails its CRC"
    if statistics is None:
        return None if not footer.summary_start else "has no statistics record"
    read = sum(n for n, _, _ in log.counts.values())
    if statistics.message_count != read:
        return f"counts {statistics.message_count} messages, the data hold {read}"
    counted = {cid: n for cid, (n, _, _) in log.counts.items()}
    if {c: n for c, n in statistics.channel_message_counts.items() if n} != counted:
        return "its message counts per channel differ from the data"
    span = log.time_range()
    if span and (statistics.message_start_time, statistics.message_end_time) != span:
        return "its time range differs from the data"
    return None


def read_log(path, topics=None) -> Log:
    """Read every readable record of the MCAP file (or bag folder) ``path``, keeping
    the messages of ``topics`` (None = all; the others are only counted).

    Raises ValueError (one line) if the file is missing, not MCAP, or not readable as
    MCAP (no valid header record). A truncated or damaged file is not an error: its
    readable part is returned with ``truncated`` saying where and why it ends.

    Parameters
    ----------
    path : str or pathlib.Path
        A bag folder or an ``.mcap`` file.
    topics : collection of str, optional
        The topics whose messages are kept.

    Returns
    -------
    Log
        Schemas, channels, metadata, the messages kept, counts per topic, and whether the
        file is ``complete``.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from std_msgs.msg import Float64
    >>> from harvester_sim.logs import McapLogger, read_log
    >>> path = Path(tempfile.mkdtemp()) / "run.mcap"
    >>> with McapLogger(path, {"model": "nfom"}) as logger:
    ...     logger.add_channel("/voltage", "std_msgs/msg/Float64")
    ...     logger.write("/voltage", Float64(data=0.5), 1_000_000)
    >>> log = read_log(path)
    >>> log.complete, log.topics()["/voltage"]["count"], log.config
    (True, 1, {'model': 'nfom'})
    >>> log.decode("/voltage")
    [(1000000, Float64(data=0.5))]
    """
    from mcap.records import (
        Channel,
        Chunk,
        DataEnd,
        Footer,
        Header,
        Message,
        Metadata,
        Schema,
        Statistics,
    )
    from mcap.stream_reader import StreamReader, breakup_chunk

    path = resolve(path)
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
        state = {"header": False, "summary": False, "footer": None, "statistics": None}

        def take(record):
            if isinstance(record, Header):
                log.profile, log.library = record.profile, record.library
                state["header"] = True
            elif isinstance(record, DataEnd):
                state["summary"] = True             # what follows is the summary
            elif state["summary"]:
                if isinstance(record, Statistics):
                    state["statistics"] = record
                elif isinstance(record, Footer):
                    state["footer"] = record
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

        ended = None
        try:
            for record in reader.records:
                if not state["header"] and not isinstance(record, Header):
                    raise ValueError("the first record is not a header")
                if isinstance(record, Chunk):
                    inner = breakup_chunk(record, validate_crc=True)   # whole chunk or none
                    for r in inner:
                        take(r)
                elif isinstance(record, Footer) and not state["summary"]:
                    state["summary"] = True          # a file without data end or summary
                    take(record)
                else:
                    take(record)
                good = stream.tell()
        except Exception as exc:  # noqa: BLE001 -- any damage ends the readable part
            if not state["header"]:
                raise ValueError(f"{path} is not a readable MCAP file (no valid header: "
                                 f"{type(exc).__name__})") from None
            what = ("closing magic incomplete" if state["footer"] is not None
                    else type(exc).__name__ or "damaged record")
            ended = f"ended at byte {good} of {size} ({what})"
        if ended is None and not state["header"]:
            raise ValueError(f"{path} is not a readable MCAP file (no header record)")
        if ended is None:
            end = stream.tell()
            if state["footer"] is None:
                ended = f"ended at byte {good} of {size} (no footer)"
            elif end != size:
                ended = f"ended at byte {end} of {size} ({size - end} bytes after the end)"
            else:
                problem = _summary_problem(stream, state["footer"], size, log,
                                           state["statistics"])
                if problem:
                    ended = f"summary at byte {state['footer'].summary_start} of {size} {problem}"
        log.complete = ended is None
        log.truncated = ended
    if log.profile not in ("ros2", "") and not log.counts:
        raise ValueError(f"{path}: MCAP profile {log.profile!r} is not ros2")
    return log
