"""The MCAP run log (issue 6): McapLogger against independent readers, crash safety,
disk-full and unwritable paths, and the reader on truncated files."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mcap")

from harvester_sim.logs import McapLogger, read_log  # noqa: E402
from harvester_sim.logs.ros2_profile import (ROS_DISTRO, message_definition,  # noqa: E402
                                              qos_from_yaml)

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
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert {k: json.loads(v) for k, v in meta["harvester_sim"].items()} == config
        assert meta["rosbag2"] == {"ROS_DISTRO": ROS_DISTRO}      # jazzy unless sourced otherwise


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
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from harvester_sim.logs.ros2_profile import qos_yaml
    import yaml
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


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_disk_full_sets_error_and_never_raises():
    from std_msgs.msg import Float64
    log = McapLogger("/dev/full", {"model": "nfom"})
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

    (tmp_path / "text.mcap").write_text("not a log")
    with pytest.raises(ValueError, match="is not an MCAP file"):
        read_log(tmp_path / "text.mcap")
    with pytest.raises(ValueError, match="cannot read"):
        read_log(tmp_path / "missing.mcap")


def test_exact_cdr_length_matches_rosbags():
    """serialize_message pads to its size estimate; the logged bytes are the exact CDR."""
    from rclpy.serialization import serialize_message
    from rosbags.typesys import Stores, get_typestore
    from harvester_sim.logs.cdr import serialize
    store = get_typestore(Stores.ROS2_JAZZY)
    names = {"/voltage": "std_msgs/msg/Float64", "/state": "sensor_msgs/msg/JointState",
             "/parameter_events": "rcl_interfaces/msg/ParameterEvent",
             "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
             "/clock": "rosgraph_msgs/msg/Clock"}
    for topic, msg in _messages().items():
        data = serialize(msg)
        assert serialize_message(msg).startswith(data)
        again = store.serialize_cdr(store.deserialize_cdr(data, names[topic]), names[topic])
        assert len(again) == len(data)
