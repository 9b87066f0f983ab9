"""Replaying run logs onto ROS topics over real DDS between processes."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from _runlog import write_run_log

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
node.create_subscription(Float64, topic, on_voltage, QoSProfile(depth=max(expect, 1)))
print("ready", flush=True)
deadline = time.monotonic() + 60
while len(got) < expect and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
settle = time.monotonic() + 0.3                 # the /clock messages still queued
while time.monotonic() < settle:
    rclpy.spin_once(node, timeout_sec=0.05)
got.append([time.monotonic(), node.get_clock().now().nanoseconds, None])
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
    node.create_subscription(cls, topic, on_message, QoSProfile(depth=20000), raw=True)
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


def _replay_to_listener(env, tmp_path, topic, expect, *args, sim_time=False):
    """Replay with ``args`` while a listener on ``topic`` waits for ``expect`` voltages:
    (the replay's result, the receipts [wall s, listener clock ns, value], the listener's
    final [wall s, clock ns, None])."""
    out = tmp_path / "got.json"
    sub = _start(SUBSCRIBER, [topic, expect, out, int(sim_time)], env, tmp_path, "listener")
    try:              # the listener is there: wait as long as discovery takes on a busy machine
        done = _replay(env, *args, "--wait", 30)
        assert done.returncode == 0, done.stderr
        sub.wait(30)
    finally:
        _stop(sub)
    *got, final = json.loads(out.read_text())
    return done, got, final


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


@pytest.mark.serial
@pytest.mark.parametrize("rate", [2.0])
def test_subscriber_receives_the_logged_voltages(small_log, ros_env, tmp_path, rate):
    path, _ = small_log
    logged = _rosbags(path, "/nfom/voltage")
    _, got, _ = _replay_to_listener(ros_env, tmp_path, "/replayed/voltage", len(logged), path,
                                    "--rate", rate, "--topics", "/nfom/voltage",
                                    "--remap", "/nfom/voltage:=/replayed/voltage")
    assert [g[2] for g in got] == [v for _, v in logged]          # count, values, order
    # receipt times against logged times: a straight line of slope 1/rate (least squares,
    # so one late delivery does not decide it), and the whole span within 5 % too
    import numpy as np
    logged_s = np.array([t for t, _ in logged]) * 1e-9
    wall = np.array([g[0] for g in got])
    slope = np.polyfit(logged_s - logged_s[0], wall - wall[0], 1)[0]
    assert abs(slope * rate - 1.0) <= 0.05, slope
    span, expected = wall[-1] - wall[0], (logged_s[-1] - logged_s[0]) / rate
    assert abs(span - expected) <= 0.05 * expected, (span, expected)


@pytest.mark.serial
def test_clock_follows_the_logged_simulated_time(small_log, ros_env, tmp_path):
    path, _ = small_log
    logged = _rosbags(path, "/nfom/voltage")
    _, got, final = _replay_to_listener(ros_env, tmp_path, "/nfom/voltage", len(logged), path,
                                        "--rate", 1, "--clock", 200, "--topics", "/nfom/voltage",
                                        sim_time=True)
    assert [g[2] for g in got] == [v for _, v in logged]
    # the subscriber's clock at each receipt is the logged time of that message, to the
    # clock period (5 ms at 200 Hz and rate 1); its executor may take a queued /clock
    # before or after a queued voltage, so the typical (median) lag is what is bounded
    lag = sorted(abs(t_log - g[1]) * 1e-9 for (t_log, _), g in zip(logged, got))
    assert lag[len(lag) // 2] < 0.01, lag[len(lag) // 2]
    assert [g[1] for g in got] == sorted(g[1] for g in got) and got[0][1] > 0
    # after the replay the clock stands at the log's last simulated time
    assert final[1] == logged[-1][0]


@pytest.mark.serial
def test_node_log_truncated_by_kill_9_replays_to_its_last_chunk(ros_env, tmp_path):
    from rosgraph_msgs.msg import Clock

    from harvester_sim.logs import read_log
    from ros_harness import NodeProcess, Probe
    path = tmp_path / "runs" / "killed.mcap"
    node = NodeProcess(ros_env, {"real_time_factor": 1.0, "sample_rate": 200.0,
                                 "log_path": str(path)}, tmp_path)
    probe = None
    try:
        node.wait_started()
        probe = Probe(ros_env)
        clock = probe.record(Clock, "/clock")
        # a sample that reaches a new reader before it knows the writer is only resent at
        # the writer's next heartbeat (3 s): wait for the first clock, then let the node run
        probe.spin_until(lambda: clock, 15.0, "the node's /clock")
        probe.spin_for(3.0)
        node.stop(signal.SIGKILL)
        c = clock[-1][1].clock                 # the node's time just before the kill
        published_until = c.sec * 10**9 + c.nanosec
    finally:
        node.stop(signal.SIGKILL)
        if probe is not None:
            probe.close()
    log = read_log(path)
    assert log.truncated and not log.complete
    voltages = log.decode("/voltage")
    readable = [m.data for _, m in voltages]
    assert len(readable) > 100
    # real time: kill -9 loses at most the last second of the run
    assert published_until - voltages[-1][0] <= 1_000_000_000
    done, got, _ = _replay_to_listener(ros_env, tmp_path, "/voltage", len(readable), path,
                                       "--rate", 0, "--topics", "/voltage")
    assert "is truncated" in done.stderr and "played up to" in done.stderr
    assert [g[2] for g in got] == readable


def test_ctrl_c_stops_cleanly(small_log, ros_env):
    proc = subprocess.Popen([sys.executable, "-m", "harvester_sim.cli.main", "replay",
                             str(small_log[0]), "--loop", "--wait", "0"], env=ros_env,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert "messages on" in proc.stderr.readline()
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(15) == 130
        assert "interrupted after" in proc.stderr.read()
    finally:
        _stop(proc)


def test_plan_selects_by_time_topic_and_remap(small_log):
    from harvester_sim.logs import read_log
    from harvester_sim.logs.replay import parse_remaps, plan
    path, info = small_log
    log = read_log(path)
    whole = plan(log)
    assert len(whole.messages) == sum(info["counts"].values())
    first = log.time_range()[0]
    part = plan(log, start=0.5, duration=1.0, topics=["/n*/voltage"],
                remap=parse_remaps(["/nrom/voltage:=/rom_v"]))
    assert set(part.topics) == {"/nfom/voltage", "/rom_v"}
    times = [t for _, t, _ in part.messages]
    assert min(times) >= first + 500_000_000 and max(times) < first + 1_500_000_000
    assert part.topics["/rom_v"]["count"] == part.topics["/nfom/voltage"]["count"] > 50
    with pytest.raises(ValueError, match="old:=new"):
        parse_remaps(["/a=/b"])
    merged = plan(log, topics=["/n*/voltage"],          # one type on one topic: merged
                  remap=parse_remaps(["/nrom/voltage:=/v", "/nfom/voltage:=/v"]))
    assert set(merged.topics) == {"/v"}
    assert merged.topics["/v"]["count"] == info["counts"]["/nfom/voltage"] * 2
    with pytest.raises(ValueError, match="on one topic /v"):
        plan(log, remap=parse_remaps(["/nrom/voltage:=/v", "/nfom/state:=/v"]))


def test_payloads_that_do_not_deserialise_are_left_out_and_counted(small_log, tmp_path):
    """Each logged payload must deserialise as its type to exactly its own length (or
    that length padded to 4 bytes, as DDS may pad); the others are not played."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from harvester_sim.logs import McapLogger, read_log
    from harvester_sim.logs.cdr import serialize
    from harvester_sim.logs.replay import plan
    path = tmp_path / "mixed.mcap"
    js = JointState(name=["a"], position=[1.0])
    exact = serialize(js)
    with McapLogger(path, {}) as log:
        log.add_channel("/voltage", "std_msgs/msg/Float64")
        log.add_channel("/state", "sensor_msgs/msg/JointState")
        log.write_serialized("/voltage", serialize(Float64(data=1.0)), 0)
        log.write_serialized("/voltage", b"\x00\x01", 1)                       # too short
        log.write_serialized("/voltage", serialize(Float64(data=2.0)) + b"\0", 2)  # one too long
        log.write_serialized("/state", exact, 3)
        log.write_serialized("/state", exact + bytes(-len(exact) % 4), 4)       # DDS padding
        log.write_serialized("/state", serialize_message(js)[:len(exact) - 1], 5)
    p = plan(read_log(path))
    assert p.invalid == {"/voltage": 2, "/state": 1}
    assert [t for _, t, _ in p.messages] == [0, 3, 4]


def test_replay_bad_input(small_log, ros_env, tmp_path):
    path, _ = small_log
    for args, message in (([tmp_path / "missing.mcap"], "cannot read"),
                          ([path, "--topics", "/nothing"], "no logged topic matches /nothing")):
        done = _replay(ros_env, *args)
        assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
        assert message in done.stderr
    # a log whose JointState definition is another version than the installed one
    from mcap.writer import Writer

    from harvester_sim.logs.ros2_profile import message_definition
    other = tmp_path / "other_version.mcap"
    with open(other, "wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2")
        text = message_definition("sensor_msgs/msg/JointState").replace(
            "float64[] effort", "float32[] effort")
        schema = writer.register_schema("sensor_msgs/msg/JointState", "ros2msg", text.encode())
        channel = writer.register_channel("/state", "cdr", schema)
        writer.add_message(channel, log_time=0, data=b"\x00\x01\x00\x00" + bytes(20),
                           publish_time=0)
        writer.finish()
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
        done = _replay(ros_env, original, "--rate", 0, "--wait", 30, "--topics", *expect)
        assert done.returncode == 0, done.stderr
        counts = json.loads(rec.stdout.readline())
        rec.wait(30)
    finally:
        _stop(rec)
    assert counts == expect
    before = public(compare([log]))
    assert before["segments"][0]["status"] == "settled"
    assert public(compare([read_log(recording)])) == before
