"""The MCAP run log: McapLogger against independent readers (rosbags, the mcap library),
rosbag2's metadata and bag folders, crash safety, disk-full and bad log paths, and the
reader on truncated and damaged files."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from harvester_sim.logs import McapLogger, read_log
from harvester_sim.logs.ros2_profile import ROS_DISTRO, message_definition, qos_from_yaml

SHARE = Path(sys.prefix) / "share"


def _messages():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterValue
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    js = JointState(name=["xi", "alpha", "z1"], position=[0.1, -0.2, 0.3], effort=[12.5])
    js.header.stamp.sec, js.header.frame_id = 3, "aerofoil"
    ev = ParameterEvent(node="/harvester_sim", changed_parameters=[Parameter(
        name="u_star", value=ParameterValue(type=3, double_value=7.25))])
    diag = DiagnosticArray(status=[DiagnosticStatus(level=b"\x01", name="march", values=[
        KeyValue(key="steps", value="42")])])
    return {"/voltage": Float64(data=0.0625), "/state": js, "/parameter_events": ev,
            "/diagnostics": diag, "/clock": Clock()}


def _write(path, n=50, **kw):
    msgs = _messages()
    config = {"model": "nfom", "u_star": 7.0, "mounting": "plunge", "chi": 0.2, "r": 1.0,
              "basis": "critical,second", "package_version": "0.1.0"}
    with McapLogger(path, config, **kw) as log:
        for i in range(n):
            for topic, msg in msgs.items():
                log.write(topic, msg, 1_000_000 * i)
    return msgs, config, log


def test_read_back_with_rosbags_and_mcap_validation(tmp_path):
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    path = tmp_path / "run.mcap"
    msgs, config, log = _write(path, n=50)
    assert log.error is None

    with AnyReader([path]) as reader:
        counts = {}
        for conn, _, raw in reader.messages():
            decoded = reader.deserialize(raw, conn.msgtype)    # every message decoded
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/state":
                assert list(decoded.name) == ["xi", "alpha", "z1"]
                assert list(decoded.position) == [0.1, -0.2, 0.3]
                assert list(decoded.effort) == [12.5] and decoded.header.frame_id == "aerofoil"
            if conn.topic == "/parameter_events":
                assert decoded.changed_parameters[0].value.double_value == 7.25
        assert counts == {topic: 50 for topic in msgs}
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types["/state"] == "sensor_msgs/msg/JointState"
        assert types["/parameter_events"] == "rcl_interfaces/msg/ParameterEvent"

    with open(path, "rb") as f:                       # the mcap library's own checks
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
        assert summary.statistics.message_count == 250
        assert summary.statistics.chunk_count == len(summary.chunk_indexes) >= 1
        by_topic = {summary.channels[cid].topic: n
                    for cid, n in summary.statistics.channel_message_counts.items()}
        assert by_topic == {topic: 50 for topic in msgs}
        assert sum(1 for _ in reader.iter_messages()) == 250
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert summary.schemas[channel.schema_id].encoding == "ros2msg"
            qos = qos_from_yaml(channel.metadata["offered_qos_profiles"])
            assert qos.depth >= 1
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        records = [(m.name, m.metadata) for m in reader.iter_metadata()]
        meta = dict(records)
        assert {k: json.loads(v) for k, v in meta["harvester_sim"].items()} == config
        # rosbag2's record, at the start and (the one a reader keeps) with the final counts
        bags = [m for name, m in records if name == "rosbag2"]
        assert len(bags) == 2 and all(set(m) == {"serialized_metadata", "ROS_DISTRO"}
                                      for m in bags)
        assert meta["rosbag2"]["ROS_DISTRO"] == ROS_DISTRO       # jazzy unless sourced otherwise
        first = check_bag_metadata(yaml.safe_load(bags[0]["serialized_metadata"]))
        assert first["message_count"] == 0 and first["topics_with_message_count"] == []
        final = check_bag_metadata(yaml.safe_load(bags[-1]["serialized_metadata"]))
        assert final["relative_file_paths"] == ["run.mcap"]
        assert final["message_count"] == summary.statistics.message_count == 250
        assert final["starting_time"]["nanoseconds_since_epoch"] == 0
        assert final["duration"]["nanoseconds"] == 49_000_000
        counts = {t["topic_metadata"]["name"]: t["message_count"]
                  for t in final["topics_with_message_count"]}
        assert counts == {topic: 50 for topic in msgs}
        for topic in final["topics_with_message_count"]:
            meta = topic["topic_metadata"]
            channel = next(c for c in summary.channels.values() if c.topic == meta["name"])
            assert meta["type"] == summary.schemas[channel.schema_id].name
            assert meta["type_description_hash"] == channel.metadata["topic_type_hash"]
            assert meta["offered_qos_profiles"] == yaml.safe_load(
                channel.metadata["offered_qos_profiles"])


BAG_KEYS = {"version": int, "storage_identifier": str, "duration": dict,
            "starting_time": dict, "message_count": int, "topics_with_message_count": list,
            "compression_format": str, "compression_mode": str, "relative_file_paths": list,
            "files": list, "custom_data": dict, "ros_distro": str}
QOS_KEYS = {"history": str, "depth": int, "reliability": str, "durability": str,
            "deadline": dict, "lifespan": dict, "liveliness": str,
            "liveliness_lease_duration": dict, "avoid_ros_namespace_conventions": bool}


def check_bag_metadata(meta: dict) -> dict:
    """``meta`` holds exactly what rosbag2 Jazzy's YAML decoder of BagMetadata version 9
    reads (rosbag2_storage/yaml.hpp, qos.cpp), each with the type it converts it to;
    string policies, which the QoS decoder takes for version 9 by the type of history."""
    assert set(meta) == set(BAG_KEYS)
    for key, kind in BAG_KEYS.items():
        assert isinstance(meta[key], kind), key
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert set(meta["duration"]) == {"nanoseconds"} and meta["duration"]["nanoseconds"] >= 0
    assert set(meta["starting_time"]) == {"nanoseconds_since_epoch"}
    assert meta["files"] == [] and meta["ros_distro"] == ROS_DISTRO
    assert meta["compression_format"] == meta["compression_mode"] == ""
    assert all(isinstance(p, str) and p.endswith(".mcap") for p in meta["relative_file_paths"])
    for topic in meta["topics_with_message_count"]:
        assert set(topic) == {"topic_metadata", "message_count"}
        info = topic["topic_metadata"]
        assert set(info) == {"name", "type", "serialization_format", "offered_qos_profiles",
                             "type_description_hash"}
        assert info["serialization_format"] == "cdr"
        assert info["type_description_hash"].startswith("RIHS01_")
        for profile in info["offered_qos_profiles"]:
            assert {k: type(v) for k, v in profile.items()} == QOS_KEYS
            assert profile["history"] in ("keep_last", "keep_all")
            for key in ("deadline", "lifespan", "liveliness_lease_duration"):
                assert set(profile[key]) == {"sec", "nsec"}
    assert meta["message_count"] == sum(t["message_count"]
                                        for t in meta["topics_with_message_count"])
    return meta


def test_a_bag_folder_is_what_rosbag2_and_rosbags_read(tmp_path):
    """A log_path without .mcap is a rosbag2 bag folder: <name>/<name>_0.mcap and
    metadata.yaml, which rosbags' rosbag2 reader opens on its own."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader
    bag = tmp_path / "runs" / "harvester_sim-20250101T000000Z"
    msgs, _, log = _write(bag, n=20)
    assert log.path == bag / "harvester_sim-20250101T000000Z_0.mcap"
    assert sorted(p.name for p in bag.iterdir()) == ["harvester_sim-20250101T000000Z_0.mcap",
                                                     "metadata.yaml"]
    # the name ros2 bag reindex looks for in a folder (rosbag2_cpp Reindexer)
    import re
    assert re.fullmatch(r".+_(\d+)\.([a-zA-Z0-9])+", log.path.name)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())
    meta = check_bag_metadata(info["rosbag2_bagfile_information"])
    assert meta["relative_file_paths"] == [log.path.name] and meta["message_count"] == 100
    with Reader(bag) as reader:                       # metadata.yaml, parsed by rosbags
        assert reader.message_count == 100 and reader.ros_distro == ROS_DISTRO
        assert {c.topic: c.msgcount for c in reader.connections} == {t: 20 for t in msgs}
    with AnyReader([bag]) as reader:
        assert sum(1 for _ in reader.messages()) == 100
    assert read_log(bag).path == log.path and read_log(bag).complete   # the folder names its file


def test_backlog_counts_what_waits_for_the_writer(tmp_path):
    """``backlog``: the messages written and not yet in the MCAP writer; none after flush,
    and all of them read back."""
    log = McapLogger(tmp_path / "run.mcap", {}, flush_interval=3600.0)
    log.add_channel("/voltage", "std_msgs/msg/Float64")
    data = bytes(12)
    for i in range(7):
        log.write_serialized("/voltage", data, i)
    assert log.backlog == 7
    log.flush()
    assert log.backlog == 0
    log.close()
    assert [m[1] for m in read_log(tmp_path / "run.mcap").messages] == list(range(7))


def test_log_paths_refused_before_anything_is_written(tmp_path):
    """Nothing is overwritten; one missing folder level is created, more is a typo."""
    _write(tmp_path / "one" / "run.mcap", n=1)               # the folder is created
    _write(tmp_path / "bags" / "run1", n=1)                  # a bag in a new folder
    cases = [(tmp_path / "no" / "such" / "run.mcap", "folder .*no does not exist"),
             (tmp_path / "no" / "such" / "bag", "folder .*no does not exist"),
             (tmp_path / "one" / "run.mcap", "exists already"),
             (tmp_path / "bags" / "run1", "exists already"),
             (tmp_path / "one", "exists already"),
             (tmp_path / "one" / "run.mcap" / "x.mcap", "is not a folder")]
    (tmp_path / "dir.mcap").mkdir()
    cases.append((tmp_path / "dir.mcap", "it is a folder"))
    for path, message in cases:
        before = sorted(tmp_path.rglob("*"))
        with pytest.raises(ValueError, match=message):
            McapLogger(path, {})
        assert sorted(tmp_path.rglob("*")) == before, path


def test_without_the_mcap_package_logging_is_a_one_line_error(tmp_path):
    """The node's dependency on mcap is one clear line (the node exits with it, 2)."""
    code = ("import sys; sys.modules['mcap'] = None; sys.modules['mcap.writer'] = None\n"
            "from harvester_sim.logs import McapLogger\n"
            "try:\n    McapLogger(sys.argv[1], {})\n"
            "except ValueError as exc:\n    print(exc)\n")
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "x" / "run")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "needs the Python package mcap" in out.stdout and "pip install mcap" in out.stdout
    assert not (tmp_path / "x").exists()                    # checked before any folder


def test_schema_text_is_the_rosbag2_concatenation(tmp_path):
    """Top-level .msg text, then each dependency once behind 80 '=' and 'MSG: pkg/Type'."""
    text = message_definition("sensor_msgs/msg/JointState")
    own = (SHARE / "sensor_msgs/msg/JointState.msg").read_text()
    header = (SHARE / "std_msgs/msg/Header.msg").read_text()
    stamp = (SHARE / "builtin_interfaces/msg/Time.msg").read_text()
    sep = "\n" + "=" * 80 + "\n"
    assert text == own + sep + "MSG: std_msgs/Header\n" + header + sep + \
        "MSG: builtin_interfaces/Time\n" + stamp
    # a shared dependency is written once (Time via ParameterEvent.stamp only)
    event = message_definition("rcl_interfaces/msg/ParameterEvent")
    assert [line for line in event.splitlines() if line.startswith("MSG: ")] == [
        "MSG: builtin_interfaces/Time", "MSG: rcl_interfaces/Parameter",
        "MSG: rcl_interfaces/ParameterValue"]


def test_qos_yaml_round_trip():
    import yaml
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from harvester_sim.logs.ros2_profile import qos_yaml
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    profile = yaml.safe_load(qos_yaml(qos))[0]
    assert list(profile) == ["history", "depth", "reliability", "durability", "deadline",
                             "lifespan", "liveliness", "liveliness_lease_duration",
                             "avoid_ros_namespace_conventions"]
    assert profile["reliability"] == "best_effort" and profile["durability"] == "transient_local"
    assert profile["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    back = qos_from_yaml(qos_yaml(qos))
    assert (back.depth, back.reliability, back.durability) == (100, qos.reliability,
                                                               qos.durability)


def test_unwritable_path_is_a_clear_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ValueError, match=r"^cannot write log .*run\.mcap: "):
        McapLogger(blocker / "run.mcap", {})


def test_disk_full_sets_error_and_never_raises(tmp_path):
    from std_msgs.msg import Float64
    full = tmp_path / "full.mcap"
    full.symlink_to("/dev/full")              # a device is written, not refused as existing
    log = McapLogger(full, {"model": "nfom"})
    for i in range(1000):
        log.write("/voltage", Float64(data=float(i)), i)
    log.flush()                                       # ENOSPC here: recorded, not raised
    assert log.error and "No space left" in log.error
    log.write("/voltage", Float64(data=1.0), 2000)    # logging stopped, still no exception
    log.close()


WRITER = r"""
import signal, sys, time
from std_msgs.msg import Float64
from harvester_sim.logs import McapLogger
log = McapLogger(sys.argv[1], {"model": "nfom"}, flush_interval=1.0)
signal.signal(signal.SIGTERM, lambda *a: (log.close(), sys.exit(0)))
print("started", flush=True)
i = 0
while True:                      # data = the wall time of the write
    log.write("/voltage", Float64(data=time.time()), i * 1000)
    i += 1
    time.sleep(0.001)
"""


def _writer(tmp_path, path):
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    proc = subprocess.Popen([sys.executable, str(script), str(path)], stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "started"
    return proc


@pytest.mark.serial
def test_kill_9_loses_at_most_the_last_second(tmp_path):
    path = tmp_path / "killed.mcap"
    proc = _writer(tmp_path, path)
    try:
        time.sleep(3.5)
        killed_at = time.time()
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        proc.kill()
    log = read_log(path)
    assert not log.complete and log.truncated
    values = [m.data for _, m in log.decode("/voltage")]
    assert len(values) > 500
    assert values == sorted(values)
    lost = killed_at - values[-1]
    print(f"lost {lost:.3f} s")
    assert lost <= 1.0                                # at most the last second is lost


def test_sigterm_leaves_a_fully_indexed_file(tmp_path):
    from mcap.reader import make_reader
    path = tmp_path / "terminated.mcap"
    proc = _writer(tmp_path, path)
    try:
        time.sleep(1.5)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(10) == 0
    finally:
        proc.kill()
    log = read_log(path)
    assert log.complete and log.truncated is None
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes
        assert summary.statistics.message_count == len(log.messages) > 100


def test_truncated_file_reads_to_the_last_complete_chunk(tmp_path):
    path = tmp_path / "whole.mcap"
    with McapLogger(path, {}) as log:
        from std_msgs.msg import Float64
        for i in range(3000):
            log.write("/voltage", Float64(data=float(i)), i)
            if i % 1000 == 999:
                log.flush()                               # chunks of 1000
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:len(data) * 2 // 3])
    log = read_log(cut)
    assert log.truncated and not log.complete
    values = [m.data for _, m in log.decode("/voltage")]
    assert values == [float(i) for i in range(len(values))] and len(values) in (1000, 2000)
    # a file cut short still names its rosbag2 metadata (written at the start)
    assert set(log.metadata["rosbag2"]) == {"serialized_metadata", "ROS_DISTRO"}

    (tmp_path / "text.mcap").write_text("not a log")
    with pytest.raises(ValueError, match="is not an MCAP file"):
        read_log(tmp_path / "text.mcap")
    with pytest.raises(ValueError, match="cannot read"):
        read_log(tmp_path / "missing.mcap")


def test_the_end_and_the_summary_are_verified(tmp_path):
    """Complete means: footer, closing magic, summary CRC and statistics all check out."""
    import random

    from std_msgs.msg import Float64
    path = tmp_path / "whole.mcap"
    with McapLogger(path, {}) as log:
        for i in range(100):
            log.write("/voltage", Float64(data=float(i)), i)
    data = path.read_bytes()
    assert read_log(path).complete
    summary_channel = data.rfind(b"/voltage")          # the channel record of the summary
    flipped = bytearray(data)
    flipped[summary_channel + 1] ^= 0x20
    cases = {"last_byte.mcap": (data[:-1], f"ended at byte {len(data) - 8} of {len(data) - 1} "
                                           "(closing magic incomplete)"),
             "magic.mcap": (data[:-8], "closing magic incomplete"),
             "footer.mcap": (data[:-20], "ended at byte"),
             "trailing.mcap": (data + b"\0", "1 bytes after the end"),
             "crc.mcap": (bytes(flipped), "fails its CRC")}
    for name, (content, message) in cases.items():
        (tmp_path / name).write_bytes(content)
        log = read_log(tmp_path / name)
        assert not log.complete and message in log.truncated, (name, log.truncated)
        assert len(log.messages) == 100                  # everything readable is kept
    rng = random.Random(5)
    noise = tmp_path / "noise.mcap"
    noise.write_bytes(data[:8] + bytes(rng.randrange(256) for _ in range(4000)))
    with pytest.raises(ValueError, match="is not a readable MCAP file"):
        read_log(noise)


def _node_messages():
    """One message of every topic the node logs, as its own functions build them."""
    import numpy as np

    from harvester_sim.live.parameters import defaults
    from harvester_sim.ros import messages
    x = np.linspace(-0.7, 1.3, 15)
    estimate = {"alpha_deg": 3.0, "xi": 0.13, "delta_deg": 0.37, "v": 0.067, "period": 74.4,
                "omega": 0.0845, "mean_power": 4.5e-4, "mean_power_ref": 1.8e-5,
                "settled": True}
    case = {"model": "nrom", "u_star": 7.0, "chi": 0.2, "r": 1.0, "mounting": "plunge",
            "tau": 1234.5}
    status = messages.status("harvester_sim: march", "warn", "cannot keep up",
                             {"steps": 42, "paused": False, "mounting": "pitch"}, "/sim")
    return {
        "std_msgs/msg/Float64": [messages.voltage(x), messages.power(x, 0.2, 1.0)],
        "sensor_msgs/msg/JointState": [messages.joint_states(x, 1.25),
                                       messages.state(x, None, 12.5, 1.25),
                                       messages.state(x, np.arange(4.0), 12.5, 1.25)],
        "diagnostic_msgs/msg/DiagnosticStatus": [messages.lco(estimate, case, "/sim"),
                                                 messages.lco(None, case, "/sim")],
        "diagnostic_msgs/msg/DiagnosticArray": [messages.diagnostics([status, status], 2.5)],
        "rosgraph_msgs/msg/Clock": [messages.clock(3.75)],
        "rcl_interfaces/msg/ParameterEvent": [
            messages.parameter_event("/harvester_sim", defaults(), 0.0, new=True),
            messages.parameter_event("/harvester_sim", {"mounting": "flap", "u_star": 7.25},
                                     4.5)],
    }


def test_logged_cdr_bytes_equal_an_independent_serializer():
    """The logged bytes are rclpy's, cut to the exact CDR length with zero alignment
    padding: byte for byte what rosbags' CDR writer makes of the same message, for every
    message type the node logs; rclpy's own bytes differ only in the padding."""
    from rclpy.serialization import serialize_message
    from rosbags.typesys import Stores, get_typestore

    from harvester_sim.logs.cdr import layout, serialize
    store = get_typestore(Stores.ROS2_JAZZY)
    for type_name, msgs in _node_messages().items():
        for msg in msgs:
            data = serialize(msg)
            again = store.serialize_cdr(store.deserialize_cdr(data, type_name), type_name)
            assert bytes(again) == data, type_name
            raw = serialize_message(msg)[:len(data)]
            length, gaps = layout(msg)
            padding = {i for a, b in gaps for i in range(a, b)}
            assert length == len(data)
            assert all(raw[i] == data[i] for i in range(length) if i not in padding)
            assert all(data[i] == 0 for i in padding)
