"""Exact CDR length of an rclpy message.

``rclpy.serialization.serialize_message`` (rmw_fastrtps) returns a buffer as long as
its size *estimate*, i.e. the CDR data followed by up to several unused bytes. Readers
that check the length (``rosbags``) reject such records, so the logger cuts the buffer to
the length computed here: XCDR1 (classic CDR) alignment, each primitive aligned to its
size (at most 8) relative to the end of the 4-byte encapsulation header.
"""
from __future__ import annotations

import re
from functools import lru_cache

_PRIMITIVE_SIZE = {"boolean": 1, "octet": 1, "char": 1, "uint8": 1, "int8": 1,
                   "int16": 2, "uint16": 2, "int32": 4, "uint32": 4, "float": 4,
                   "int64": 8, "uint64": 8, "double": 8}
_SEQUENCE = re.compile(r"^sequence<([^,>]+)(?:,\s*\d+)?>$")
_ARRAY = re.compile(r"^(.+)\[(\d+)\]$")


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) // size * size


@lru_cache(maxsize=None)
def _fields(cls) -> tuple:
    return tuple(cls.get_fields_and_field_types().items())


def _element(offset: int, kind: str, value) -> int:
    size = _PRIMITIVE_SIZE.get(kind)
    if size is not None:
        return _align(offset, size) + size
    if kind.startswith("string"):
        return _align(offset, 4) + 4 + len(value.encode("utf-8")) + 1
    if kind.startswith("wstring"):
        return _align(offset, 4) + 4 + 4 * len(value)
    return _message(offset, value)


def _elements(offset: int, kind: str, values) -> int:
    size = _PRIMITIVE_SIZE.get(kind)
    if size is not None:                      # contiguous primitives: one alignment
        return _align(offset, size) + size * len(values) if len(values) else offset
    for v in values:
        offset = _element(offset, kind, v)
    return offset


def _message(offset: int, msg) -> int:
    for name, kind in _fields(type(msg)):
        value = getattr(msg, name)
        m = _SEQUENCE.match(kind)
        if m:
            offset = _elements(_align(offset, 4) + 4, m.group(1), value)
            continue
        m = _ARRAY.match(kind)
        if m:
            offset = _elements(offset, m.group(1), value)
            continue
        offset = _element(offset, kind, value)
    return offset


def cdr_length(msg) -> int:
    """Length in bytes (encapsulation header included) of the CDR form of ``msg``."""
    return 4 + _message(0, msg)


def serialize(msg) -> bytes:
    """``serialize_message(msg)`` cut to its exact CDR length."""
    from rclpy.serialization import serialize_message
    data = serialize_message(msg)
    return data[:cdr_length(msg)]
