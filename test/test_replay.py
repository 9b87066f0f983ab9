"""Replaying run logs onto ROS topics over real DDS between processes (issue 9)."""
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

from _runlog import write_run_log  # noqa: E402

pytestmark = pytest.mark.ros

SUBSCRIBER = r"""
import json, sys, time
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from std_msgs.msg import Float64
topic, expect, out, sim_time = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4] == "1"
rclpy.init()
node = rclpy.create_node("listener", parameter_overrides=[
    Parameter("use_sim_time", Parameter.Type.BOOL, sim_time)])
got = []
def on_voltage(msg):
    got.append([time.monotonic(), node.get_clock().now().nanoseconds, msg.data])
node.create_subscription(Float64, topic, on_voltage, QoSProfile(depth=1000))
print("ready", flush=True)
deadline = time.monotonic() + 60
while len(got) < expect and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
json.dump(got, open(out, "w"))
node.destroy_node()
rclpy.shutdown()
"""

RECORDER = r"""
import json, sys, time
import rclpy
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rcl_interfaces.msg import ParameterEvent
from sensor_msgs.msg import JointState
from harvester_sim.logs import McapLogger
out, config, expect = sys.argv[1], json.loads(sys.argv[2]), json.loads(sys.argv[3])
rclpy.init()
node = rclpy.create_node("recorder")
log = McapLogger(out, config)
counts = dict.fromkeys(expect, 0)
def recorder(topic, cls):
    log.add_channel(topic, "sensor_msgs/msg/JointState" if cls is JointState
                    else "rcl_interfaces/msg/ParameterEvent")
    def on_message(data):
        msg = deserialize_message(data, cls)
        if cls is ParameterEvent and msg.node != config["node"]:
            return                              # other nodes' own parameter events
        stamp = msg.header.stamp if cls is JointState else msg.stamp
        log.write_serialized(topic, data, stamp.sec * 10**9 + stamp.nanosec)
        counts[topic] += 1
    node.create_subscription(cls, topic, on_message, QoSProfile(depth=1000), raw=True)
for topic in expect:
    recorder(topic, ParameterEvent if topic == "/parameter_events" else JointState)
print("ready", flush=True)
deadline = time.monotonic() + 90
while counts != expect and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
log.close()
print(json.dumps(counts), flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def _start(script, args, env, tmp_path, name):
    path = tmp_path / f"{name}.py"
    path.write_text(script)
    proc = subprocess.Popen([sys.executable, str(path), *map(str, args)], env=env,
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    return proc


def _replay(env, *args, timeout=90):
    return subprocess.run([sys.executable, "-m", "harvester_sim.cli.main", "replay", *map(str, args)],
                          env=env, capture_output=True, text=True, timeout=timeout)


def _stop(*procs):
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
        proc.wait(10)


def _rosbags(path, topic):
    """(log time ns, value) of ``topic`` read independently with rosbags."""
    from rosbags.highlevel import AnyReader
    with AnyReader([Path(path)]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [(t, reader.deserialize(raw, c.msgtype).data)
                for c, t, raw in reader.messages(connections=conns)]


@pytest.fixture(scope="module")
def small_log(tmp_path_factory):
    """A `model: both` run of 2.75 s simulated time, 400 samples a topic, one U* change."""
    path = tmp_path_factory.mktemp("replay") / "small.mcap"
    info = write_run_log(path, [(7.0, 2000), (7.5, 2000)], record_every=10, omega_alpha=10.0)
    return path, info


@pytest.mark.parametrize("rate", [2.0])
def test_subscriber_receives_the_logged_voltages(small_log, ros_env, tmp_path, rate):
    path, _ = small_log
    logged = _rosbags(path, "/nfom/voltage")
    out = tmp_path / "got.json"
    sub = _start(SUBSCRIBER, ["/replayed/voltage", len(logged), out, "0"], ros_env, tmp_path,
                 "listener")
    try:
        done = _replay(ros_env, path, "--rate", rate, "--topics", "/nfom/voltage",
                       "--remap", "/nfom/voltage:=/replayed/voltage")
        assert done.returncode == 0, done.stderr
        sub.wait(30)
    finally:
        _stop(sub)
    got = json.loads(out.read_text())
    assert [g[2] for g in got] == [v for _, v in logged]          # count, values, order
    wall = got[-1][0] - got[0][0]
    expected = (logged[-1][0] - logged[0][0]) * 1e-9 / rate
    assert abs(wall - expected) <= 0.05 * expected, (wall, expected)


def test_clock_follows_the_logged_simulated_time(small_log, ros_env, tmp_path):
    path, _ = small_log
    logged = _rosbags(path, "/nfom/voltage")
    out = tmp_path / "got.json"
    sub = _start(SUBSCRIBER, ["/nfom/voltage", len(logged), out, "1"], ros_env, tmp_path,
                 "listener")
    try:
        done = _replay(ros_env, path, "--rate", 1, "--clock", 200, "--topics", "/nfom/voltage")
        assert done.returncode == 0, done.stderr
        sub.wait(30)
    finally:
        _stop(sub)
    got = json.loads(out.read_text())
    assert len(got) == len(logged)
    # the subscriber's clock at each receipt is the logged time of that message, to the
    # clock period (5 ms wall = 5 ms simulated at rate 1) plus delivery jitter
    lag = [(t_log - g[1]) * 1e-9 for (t_log, _), g in zip(logged, got)]
    assert all(g[1] > 0 for g in got)
    assert max(abs(x) for x in lag[1:]) < 0.05, max(lag)
    assert [g[1] for g in got] == sorted(g[1] for g in got)


WRITER = r"""
import sys, time
from std_msgs.msg import Float64
from harvester_sim.logs import McapLogger
log = McapLogger(sys.argv[1], {"model": "nfom"})
print("ready", flush=True)
i = 0
while True:
    log.write("/voltage", Float64(data=float(i)), i * 1_000_000)
    i += 1
    time.sleep(0.0005)
"""


def test_log_truncated_by_kill_9_replays_to_its_last_chunk(ros_env, tmp_path):
    from harvester_sim.logs import read_log
    path = tmp_path / "killed.mcap"
    writer = _start(WRITER, [path], ros_env, tmp_path, "writer")
    time.sleep(2.5)
    writer.send_signal(signal.SIGKILL)
    _stop(writer)
    readable = [m.data for _, m in read_log(path).decode("/voltage")]
    assert len(readable) > 100
    out = tmp_path / "got.json"
    sub = _start(SUBSCRIBER, ["/voltage", len(readable), out, "0"], ros_env, tmp_path,
                 "listener")
    try:
        done = _replay(ros_env, path, "--rate", 0)
        assert done.returncode == 0, done.stderr
        assert "is truncated" in done.stderr and "played up to" in done.stderr
        sub.wait(30)
    finally:
        _stop(sub)
    assert [g[2] for g in json.loads(out.read_text())] == readable


def test_replay_bad_input(small_log, ros_env, tmp_path):
    path, _ = small_log
    for args, message in (([tmp_path / "missing.mcap"], "cannot read"),
                          ([path, "--topics", "/nothing"], "no logged topic matches /nothing")):
        done = _replay(ros_env, *args)
        assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
        assert message in done.stderr
    # a log whose JointState definition is another version than the installed one
    from harvester_sim.logs import McapLogger
    other = tmp_path / "other_version.mcap"
    with McapLogger(other, {}) as log:
        log.add_channel("/state", "sensor_msgs/msg/JointState")
        log.write_serialized("/state", b"\x00\x01\x00\x00", 0)
    data = other.read_bytes().replace(b"float64[] effort", b"float32[] effort")
    other.write_bytes(data)
    done = _replay(ros_env, other)
    assert done.returncode == 2 and "differs from the installed definition" in done.stderr


def test_compare_survives_a_round_trip_through_dds(ros_env, tmp_path):
    from harvester_sim.logs import read_log
    from harvester_sim.logs.compare import compare, public
    original = tmp_path / "original.mcap"
    info = write_run_log(original, [(7.0, 50000)], record_every=10, omega_alpha=10.0,
                         extra_topics=False)
    log = read_log(original)
    expect = {t: n for t, n in info["counts"].items() if t.endswith("/state")}
    expect["/parameter_events"] = 0
    recording = tmp_path / "recording.mcap"
    config = {**log.config, "node": "/sim"}
    rec = _start(RECORDER, [recording, json.dumps(config), json.dumps(expect)], ros_env,
                 tmp_path, "recorder")
    try:
        done = _replay(ros_env, original, "--rate", 0, "--topics", *expect)
        assert done.returncode == 0, done.stderr
        counts = json.loads(rec.stdout.readline())
        rec.wait(30)
    finally:
        _stop(rec)
    assert counts == expect
    before = public(compare([log]))
    assert before["segments"][0]["status"] == "settled"
    assert public(compare([read_log(recording)])) == before
