"""What makes an MCAP file a ROS 2 bag: message definitions, offered-QoS YAML and the
bag metadata, each written exactly as rosbag2 (Jazzy) writes it, so that ``ros2 bag``,
Foxglove, PlotJuggler and ``rosbags`` open our logs.

The parts:

* the ``ros2msg`` schema of a type is its ``.msg`` text followed, for every dependency
  not seen before (depth first, in sorted order), by a newline, a line of 80 ``=``, a line
  ``MSG: pkg/Type`` and that type's text (rosbag2_cpp LocalMessageDefinitionSource);
* the ``offered_qos_profiles`` channel metadata is a YAML list of profiles with policies
  spelled as strings and durations as ``{sec, nsec}`` (rosbag2's QoS YAML of bag version
  9; its reader tells this form from the integer policies of older bags by the type of
  ``history``, whatever the ROS distribution);
* ``topic_type_hash`` is the type's RIHS01 hash (from the installed type description);
* the ``rosbag2`` metadata record holds ``serialized_metadata``, the bag's BagMetadata
  YAML (version 9, every key; what ``MCAPStorage::update_metadata`` writes and
  ``MCAPStorage::read_metadata`` parses), and ``ROS_DISTRO``; the same BagMetadata under
  ``rosbag2_bagfile_information`` is a bag folder's ``metadata.yaml``.
"""
from __future__ import annotations

import json
import os
import re
import sys
from functools import lru_cache
from pathlib import Path

import yaml

# a field type at the start of a line ("std_msgs/Header header", "float64[] position")
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
               "uint16", "int32", "uint32", "int64", "uint64", "string"}
_TYPE_NAME = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:(msg)/)?([a-zA-Z][a-zA-Z0-9_]*)$")

# RMW_DURATION_INFINITE as the DDS layer reports an unset duration
INFINITE = {"sec": 9223372036, "nsec": 854775807}
DEFAULT_QOS = {"history": "keep_last", "depth": 10, "reliability": "reliable",
               "durability": "volatile"}


def split_type(type_name: str) -> tuple[str, str]:
    """``"pkg/msg/Type"`` or ``"pkg/Type"`` -> ``("pkg", "Type")``."""
    m = _TYPE_NAME.match(type_name)
    if m is None:
        raise ValueError(f"not a ROS message type name: {type_name!r}")
    return m.group(1), m.group(3)


def _share_dirs(package: str) -> list[Path]:
    dirs = []
    try:
        from ament_index_python.packages import get_package_share_directory
        dirs.append(Path(get_package_share_directory(package)))
    except Exception:  # not on AMENT_PREFIX_PATH: fall back to this environment's share/
        pass
    dirs.append(Path(sys.prefix) / "share" / package)
    return dirs


ROS_DISTRO = os.environ.get("ROS_DISTRO") or "jazzy"    # the wheels of requirements.txt


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The RIHS01 type hash of ``type_name`` ("" when no type description is installed)."""
    package, name = split_type(type_name)
    full = f"{package}/msg/{name}"
    for share in _share_dirs(package):
        path = share / "msg" / f"{name}.json"
        if path.is_file():
            for entry in json.loads(path.read_text(encoding="utf-8")).get("type_hashes", []):
                if entry.get("type_name") == full:
                    return entry.get("hash_string", "")
    return ""


@lru_cache(maxsize=None)
def _msg_text(package: str, name: str) -> str:
    for share in _share_dirs(package):
        path = share / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text(encoding="utf-8")
    raise ValueError(f"no .msg definition found for {package}/msg/{name}")


def _dependencies(text: str, package: str) -> list[str]:
    deps = set()
    for m in _FIELD_TYPE.finditer(text):
        t = m.group(1)
        if t not in _PRIMITIVES:
            deps.add(t if "/" in t else f"{package}/{t}")
    return sorted(deps)


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``type_name`` as rosbag2 stores it."""
    seen: set[str] = set()

    def text_of(name: str) -> str:
        package, msg = split_type(name)
        text = _msg_text(package, msg)
        out = text
        for dep in _dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + "=" * 80 + "\nMSG: " + dep + "\n" + text_of(dep)
        return out

    return text_of(type_name)


def _duration(value) -> dict:
    ns = int(getattr(value, "nanoseconds", value) or 0)
    return dict(INFINITE) if ns <= 0 else {"sec": ns // 10**9, "nsec": ns % 10**9}


def _policy(value, default: str) -> str:
    name = getattr(value, "name", None)
    if name is None:
        return str(value) if value else default
    name = name.lower()
    return default if name == "system_default" else name


def qos_profile_dict(qos=None) -> dict:
    """One offered profile as rosbag2 records it, from an rclpy ``QoSProfile`` or None.

    Unset (zero) durations are written as infinite and system-default liveliness as
    automatic: the values the DDS layer reports to a recorder for such a publisher.
    """
    if qos is None:
        return {**DEFAULT_QOS, "deadline": dict(INFINITE), "lifespan": dict(INFINITE),
                "liveliness": "automatic", "liveliness_lease_duration": dict(INFINITE),
                "avoid_ros_namespace_conventions": False}
    return {"history": _policy(qos.history, "keep_last"), "depth": int(qos.depth),
            "reliability": _policy(qos.reliability, "reliable"),
            "durability": _policy(qos.durability, "volatile"),
            "deadline": _duration(qos.deadline), "lifespan": _duration(qos.lifespan),
            "liveliness": _policy(qos.liveliness, "automatic"),
            "liveliness_lease_duration": _duration(qos.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions)}


def qos_yaml(qos=None) -> str:
    """The ``offered_qos_profiles`` channel metadata: a YAML list of one profile."""
    return yaml.safe_dump([qos_profile_dict(qos)], sort_keys=False, default_flow_style=False)


def qos_from_yaml(text: str):
    """An rclpy ``QoSProfile`` from ``offered_qos_profiles`` (first profile; rclpy default
    when empty). Accepts the integer policies of older rosbag2 versions too."""
    from rclpy.duration import Duration
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        LivelinessPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    profiles = yaml.safe_load(text) if text else None
    p = profiles[0] if isinstance(profiles, list) and profiles else {}
    if not isinstance(p, dict):
        raise ValueError("offered_qos_profiles is not a list of QoS profiles")

    def policy(enum, key, default):
        value = p.get(key, default)
        if isinstance(value, int):
            return enum(value)
        value = str(value).upper()
        return enum[value] if value in enum.__members__ else enum[default.upper()]

    def duration(key):
        d = p.get(key) or {}
        sec, nsec = int(d.get("sec", 0)), int(d.get("nsec", 0))
        if (sec, nsec) == (INFINITE["sec"], INFINITE["nsec"]) or sec >= 2**31 - 1:
            return Duration()                      # infinite = unset
        return Duration(seconds=sec, nanoseconds=nsec)

    history = policy(HistoryPolicy, "history", "keep_last")
    depth = int(p.get("depth", 10))
    if history == HistoryPolicy.KEEP_LAST and depth <= 0:   # recorded endpoint info
        depth = 10
    return QoSProfile(history=history, depth=depth,
                      reliability=policy(ReliabilityPolicy, "reliability", "reliable"),
                      durability=policy(DurabilityPolicy, "durability", "volatile"),
                      deadline=duration("deadline"), lifespan=duration("lifespan"),
                      liveliness=policy(LivelinessPolicy, "liveliness", "automatic"),
                      liveliness_lease_duration=duration("liveliness_lease_duration"),
                      avoid_ros_namespace_conventions=bool(
                          p.get("avoid_ros_namespace_conventions", False)))


BAG_VERSION = 9
"""BagMetadata version of rosbag2 Jazzy."""
STORAGE_IDENTIFIER = "mcap"


def bag_metadata(relative_file: str, topics=(), start_ns: int | None = None,
                 end_ns: int | None = None) -> dict:
    """rosbag2's BagMetadata (version 9) of the MCAP file ``relative_file`` (its name only).

    ``topics``: ``(name, type, qos, type_hash, message_count)`` per topic, ``qos`` one
    offered profile as :func:`qos_profile_dict`; ``start_ns``/``end_ns`` the first and last
    log time (None: no message). ``files`` stays empty, as ``ros2 bag reindex`` writes it:
    ``relative_file_paths`` names the storage file. Chunk compression inside the MCAP file
    is not rosbag2 compression, so ``compression_format``/``compression_mode`` are empty.
    """
    topics = list(topics)
    empty = start_ns is None
    return {
        "version": BAG_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": 0 if empty else int(end_ns - start_ns)},
        "starting_time": {"nanoseconds_since_epoch": 0 if empty else int(start_ns)},
        "message_count": sum(int(t[4]) for t in topics),
        "topics_with_message_count": [
            {"topic_metadata": {"name": name, "type": kind, "serialization_format": "cdr",
                                "offered_qos_profiles": [qos],
                                "type_description_hash": type_hash},
             "message_count": int(count)}
            for name, kind, qos, type_hash, count in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [relative_file],
        "files": [],
        "custom_data": {},
        "ros_distro": ROS_DISTRO,
    }


def metadata_yaml(metadata: dict, *, bag_file: bool = False) -> str:
    """BagMetadata as YAML: the ``serialized_metadata`` text, or with ``bag_file`` a bag
    folder's ``metadata.yaml`` (under ``rosbag2_bagfile_information``)."""
    body = {"rosbag2_bagfile_information": metadata} if bag_file else metadata
    return yaml.safe_dump(body, sort_keys=False, default_flow_style=False)
