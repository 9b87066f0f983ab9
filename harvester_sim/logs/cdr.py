"""The exact CDR bytes of an rclpy message: its length, with zero alignment padding.

``rclpy.serialization.serialize_message`` (rmw_fastrtps) returns a buffer as long as its
size *estimate* (the CDR data followed by up to several unused bytes), and it skips the
alignment gaps without writing them, so they hold whatever the buffer held before (seen:
fragments of other strings). Readers that check the length (``rosbags``) reject such
records, and a log should not carry stale memory, so the logger cuts the buffer to the
length computed here and zeroes every alignment gap: the bytes are then those of an
independent CDR writer. Layout: XCDR1 (classic CDR), each primitive aligned to its size
(at most 8) relative to the end of the 4-byte encapsulation header.
"""
from __future__ import annotations

import importlib
import re
import struct
from functools import lru_cache

import numpy as np

_PRIMITIVE_SIZE = {"boolean": 1, "octet": 1, "char": 1, "uint8": 1, "int8": 1,
                   "int16": 2, "uint16": 2, "int32": 4, "uint32": 4, "float": 4,
                   "int64": 8, "uint64": 8, "double": 8}
_SEQUENCE = re.compile(r"^sequence<([^,>]+)(?:,\s*\d+)?>$")
_ARRAY = re.compile(r"^(.+)\[(\d+)\]$")
HEADER = 4
"""Bytes of the encapsulation header (representation id and options)."""
_ZEROS = bytes(8)                     # an alignment gap is at most 7 bytes


def _align(offset: int, size: int, gaps: list) -> int:
    aligned = (offset + size - 1) // size * size
    if aligned != offset:
        gaps.append((offset, aligned))
    return aligned


@lru_cache(maxsize=None)
def _plan(cls) -> tuple:
    """Per field of ``cls``: (name, how, element kind, primitive size or None), with how
    "sequence", "array" or "one"; parsed once per message class."""
    out = []
    for name, kind in cls.get_fields_and_field_types().items():
        how = "one"
        m = _SEQUENCE.match(kind)
        if m:
            how, kind = "sequence", m.group(1)
        else:
            m = _ARRAY.match(kind)
            if m:
                how, kind = "array", m.group(1)
        out.append((name, how, kind, _PRIMITIVE_SIZE.get(kind)))
    return tuple(out)


@lru_cache(maxsize=None)
def _packed(cls) -> tuple[int, int] | None:
    """(alignment, size) of a message class whose CDR form is a run of primitives, the
    first the widest and no gap between them wherever it starts on that alignment
    (geometry_msgs/Point, std_msgs/ColorRGBA, ...): a sequence of them is one block.
    None for any other class."""
    align = offset = 0
    for _, how, _, size in _plan(cls):
        if how != "one" or size is None:
            return None
        align = align or size
        if size > align or offset % size:
            return None
        offset += size
    return (align, offset) if align and offset % align == 0 else None


def _element(offset: int, kind: str, size, value, gaps: list, at=None, path=()) -> int:
    if size is not None:
        offset = _align(offset, size, gaps)
        if at is not None:
            at[path] = offset
        return offset + size
    if kind.startswith("string"):
        offset = _align(offset, 4, gaps)
        if at is not None:
            at[path] = offset
        return offset + 4 + len(value.encode("utf-8")) + 1
    if kind.startswith("wstring"):
        return _align(offset, 4, gaps) + 4 + 4 * len(value)
    return _message(offset, value, gaps, at, path)


def _message(offset: int, msg, gaps: list, at: dict | None = None, path: tuple = ()) -> int:
    """End offset of ``msg`` laid out from ``offset``; gaps appended to ``gaps``, and with
    ``at`` the offset of every primitive, string and sequence block by its field path."""
    for name, how, kind, size in _plan(type(msg)):
        value = getattr(msg, name)
        here = path + (name,)
        if how == "one":
            offset = _element(offset, kind, size, value, gaps, at, here)
            continue
        if how == "sequence":
            offset = _align(offset, 4, gaps) + 4
        if size is not None:                  # contiguous primitives: one alignment
            if len(value):
                offset = _align(offset, size, gaps)
                if at is not None:
                    at[here] = offset
                offset += size * len(value)
            continue
        nested = len(value) and not kind.startswith(("string", "wstring"))
        packed = _packed(type(value[0])) if nested else None
        if packed is not None:                # contiguous packed messages: the same
            offset = _align(offset, packed[0], gaps)
            if at is not None:
                at[here] = offset
            offset += packed[1] * len(value)
            continue
        for i, v in enumerate(value):
            offset = _element(offset, kind, None, v, gaps, at, here + (i,))
    return offset


def layout(msg) -> tuple[int, list[tuple[int, int]]]:
    """(length in bytes with the header, [(start, end) of each alignment gap]) of the
    CDR form of ``msg``; offsets count from the start of the buffer."""
    gaps: list = []
    end = _message(0, msg, gaps)
    return HEADER + end, [(HEADER + a, HEADER + b) for a, b in gaps]


def cdr_length(msg) -> int:
    """Length in bytes (encapsulation header included) of the CDR form of ``msg``."""
    return layout(msg)[0]


def serialize(msg) -> bytes:
    """``serialize_message(msg)`` cut to its exact CDR length, alignment gaps zeroed: for a
    message of strings, octets and 32-bit integers (diagnostic_msgs, std_msgs/Header) the
    same bytes written directly (:func:`_writer`), otherwise rclpy's cut and cleaned."""
    write = _writer(type(msg))
    if write is None:
        return _cleaned(msg)
    out = bytearray(ENCAPSULATION)
    write(out, msg)
    return bytes(out)


def _cleaned(msg) -> bytes:
    """rclpy's CDR bytes of ``msg`` cut to the layout's length, its alignment gaps zeroed."""
    from rclpy.serialization import serialize_message
    data = serialize_message(msg)
    length, gaps = layout(msg)
    if len(data) < length:
        raise ValueError(f"{type(msg).__name__}: rclpy wrote {len(data)} bytes, the CDR "
                         f"layout needs {length}")
    out = bytearray(data[:length])
    for start, end in gaps:
        out[start:end] = _ZEROS[:end - start]
    return bytes(out)


ENCAPSULATION = b"\x00\x01\x00\x00"
"""The encapsulation header of little-endian classic CDR (as rmw_fastrtps writes it)."""
_WORDS = {"int32": struct.Struct("<i"), "uint32": struct.Struct("<I")}
_LENGTH = _WORDS["uint32"]


def _put_string(out: bytearray, text: str) -> None:
    # 4-byte alignment after the 4-byte header is alignment of the whole buffer
    out += _ZEROS[:-len(out) & 3]
    data = text.encode("utf-8")
    out += _LENGTH.pack(len(data) + 1)
    out += data
    out += b"\x00"


def _field(name: str, how: str, kind: str, size):
    """A writer ``(out, msg)`` of one field for :func:`_writer`, None if not written directly."""
    nested = _writer(_message_class(kind)) if size is None and "/" in kind else None
    if how == "one":
        word = _WORDS.get(kind)
        if kind == "string":
            return lambda out, msg: _put_string(out, getattr(msg, name))
        if kind == "octet":                     # rclpy holds an octet as one byte
            return lambda out, msg: out.extend(getattr(msg, name))
        if word is not None:
            def put_word(out, msg):
                out += _ZEROS[:-len(out) & 3]
                out += word.pack(getattr(msg, name))
            return put_word
        if nested is not None:
            return lambda out, msg: nested(out, getattr(msg, name))
        return None
    put = _put_string if kind == "string" else nested
    if how != "sequence" or put is None:
        return None

    def put_sequence(out, msg):
        items = getattr(msg, name)
        out += _ZEROS[:-len(out) & 3]
        out += _LENGTH.pack(len(items))
        for item in items:
            put(out, item)
    return put_sequence


def _message_class(kind: str):
    """The rclpy class of ``pkg/Type`` (``pkg/msg/Type``)."""
    package, *_, name = kind.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


@lru_cache(maxsize=None)
def _writer(cls):
    """A function ``(out, msg)`` that appends the CDR of a ``cls`` message (after the
    header) to bytearray ``out``, for classes of strings, octets, int32/uint32 and nested
    such messages and sequences of them: no alignment exceeds 4, so every gap is written
    as zeros where it falls. None for any other class."""
    fields = [_field(*entry) for entry in _plan(cls)]
    if any(f is None for f in fields):
        return None

    def write(out, msg):
        for f in fields:
            f(out, msg)
    return write


def offsets(msg) -> dict[tuple, int]:
    """Byte offset (from the start of the buffer) of every primitive field of ``msg``, of
    every string's length word and of the first element of every non-empty sequence of
    primitives or packed messages, keyed by field path (``("markers", 3, "pose",
    "position", "x")``; a sequence's elements by index)."""
    at: dict = {}
    _message(0, msg, [], at)
    return {path: HEADER + offset for path, offset in at.items()}


class Template:
    """The CDR bytes of one message, rewritten in place where values change.

    For a message whose layout stays (the same string lengths and sequence sizes): it is
    serialised once and :meth:`pack` then writes new values at their offsets, so a frame
    costs a few ``struct.pack_into`` calls instead of a conversion of the whole message.
    """

    def __init__(self, msg):
        self.data = bytearray(serialize(msg))
        self.at = offsets(msg)

    def pack(self, path: tuple, fmt: str, *values) -> None:
        """Write ``values`` (``struct`` format ``fmt``, little-endian) at field ``path``."""
        struct.pack_into("<" + fmt, self.data, self.at[path], *values)

    def bytes(self) -> bytes:
        """The message's CDR bytes as they stand."""
        return bytes(self.data)


STAMP = ("header", "stamp")


class Batch:
    """The CDR bytes of many messages of one layout at once, filled column by column.

    Parameters
    ----------
    msg : a message of the layout (its constant fields are copied to every message).
    fields : name -> (field path, number of float64 values) of what varies; with
        ``stamped`` the header stamp varies too, given as nanoseconds.

    Examples
    --------
    >>> from std_msgs.msg import Float64
    >>> batch = Batch(Float64(), {"data": (("data",), 1)})
    >>> batch.encode(2, data=[1.0, -2.0]) == [serialize(Float64(data=1.0)),
    ...                                        serialize(Float64(data=-2.0))]
    True
    """

    def __init__(self, msg, fields: dict[str, tuple[tuple, int]], *, stamped: bool = False):
        at = offsets(msg)
        self.template = np.frombuffer(serialize(msg), dtype=np.uint8)
        names, formats, where = [], [], []
        if stamped:
            names += ["sec", "nanosec"]
            formats += ["<i4", "<u4"]
            where += [at[STAMP + ("sec",)], at[STAMP + ("nanosec",)]]
        for name, (path, count) in fields.items():
            names.append(name)
            formats.append(("<f8", (count,)) if count > 1 else "<f8")
            where.append(at[path])
        self.dtype = np.dtype({"names": names, "formats": formats, "offsets": where,
                               "itemsize": self.template.size})
        self.stamped = stamped
        # one message (a paced tick's sample): struct packs into a copy of the template
        self._packs = {name: (where[names.index(name)], struct.Struct(f"<{count}d"))
                       for name, (_, count) in fields.items()}
        self._stamp_at = where[0] if stamped else None

    def encode(self, n: int, stamp_ns=None, **columns) -> list[bytes]:
        """``n`` messages: ``columns`` (n,) or (n, count) per field, ``stamp_ns`` (n,)."""
        if n == 1:
            return [self._one(stamp_ns, columns)]
        rec = np.empty(n, dtype=self.dtype)
        rec.view(np.uint8).reshape(n, self.template.size)[:] = self.template
        if self.stamped:
            ns = np.asarray(stamp_ns, dtype=np.int64)
            rec["sec"], rec["nanosec"] = np.divmod(ns, 1_000_000_000)
        for name, values in columns.items():
            rec[name] = values
        data, size = rec.tobytes(), self.template.size
        return [data[i:i + size] for i in range(0, n * size, size)]

    def _one(self, stamp_ns, columns: dict) -> bytes:
        """:meth:`encode` of one message: the same bytes, without the record array."""
        data = bytearray(self.template.data)
        if self.stamped:
            sec, nanosec = divmod(int(np.asarray(stamp_ns).reshape(-1)[0]), 1_000_000_000)
            _SEC_NANOSEC.pack_into(data, self._stamp_at, sec, nanosec)
        for name, values in columns.items():
            at, packer = self._packs[name]
            packer.pack_into(data, at, *np.asarray(values, dtype=float).reshape(-1).tolist())
        return bytes(data)


_SEC_NANOSEC = struct.Struct("<iI")
