"""What makes an MCAP file a ROS 2 bag: message definitions and offered-QoS YAML.

Both are written exactly as rosbag2 (Jazzy) writes them, so that ``ros2 bag play``,
Foxglove, PlotJuggler and ``rosbags`` open our logs:

* the ``ros2msg`` schema of a type is its ``.msg`` text followed, for every dependency
  not seen before (depth first, in sorted order), by a newline, a line of 80 ``=``, a line
  ``MSG: pkg/Type`` and that type's text (rosbag2_cpp LocalMessageDefinitionSource);
* the ``offered_qos_profiles`` channel metadata is a YAML list of profiles with policies
  spelled as strings (rosbag2 QoS YAML version 9) and durations as ``{sec, nsec}``;
* ``topic_type_hash`` is the type's RIHS01 hash (from the installed type description), and
  a ``rosbag2`` metadata record names the ROS distribution (``ROS_DISTRO``), which tells a
  rosbag2 reader which QoS YAML version to expect.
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
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                           ReliabilityPolicy)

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
