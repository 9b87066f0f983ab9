"""The ``flap_damper`` node between processes, with real DDS: the damper (and, for the
acceptance, the sim node) as subprocesses on the test's own domain, a probe node in this
process. First the damper alone, fed samples by the probe: one command per sample, the
arithmetic, clamping, refusals, parameters, namespaces, exits."""
from __future__ import annotations

import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ros_harness import NodeProcess, Probe, latest_status, values

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from harvester_sim.ros.flap_damper import PARAMETERS  # noqa: E402

DAMPER = Path(sys.prefix) / "bin" / "flap_damper"
JOINTS = ["plunge", "pitch", "flap"]


def wait_for(proc: NodeProcess, text: str, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while not any(text in line for line in proc.lines):
        if proc.proc.poll() is not None:
            raise AssertionError(f"exited with {proc.proc.returncode}:\n{proc.output}")
        if time.monotonic() > deadline:
            raise AssertionError(f"no {text!r} after {timeout} s:\n{proc.output}")
        time.sleep(0.05)


@pytest.fixture
def nodes(ros_env, tmp_path):
    """start(params, executable=DAMPER, ready=..., extra=()) -> NodeProcess; every process
    is stopped (SIGINT) at teardown, and must exit with 0."""
    procs = []

    def start(params, executable=DAMPER, ready="feedback u_delta", extra=()):
        proc = NodeProcess(ros_env, params, tmp_path, executable=executable, extra=extra)
        procs.append(proc)
        wait_for(proc, ready)
        return proc
    yield start
    codes = [(p.stop(), p.output) for p in reversed(procs)]
    assert all(code == 0 for code, _ in codes), codes


@pytest.fixture
def probe(ros_env):
    p = Probe(ros_env)
    yield p
    p.close()


def feeder(probe, topic="/joint_states"):
    """A publisher of samples on ``topic``, once the damper subscribes to it."""
    pub = probe.node.create_publisher(JointState, topic, 10)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 15.0, f"a subscriber of {topic}")
    return pub


def sample(position, velocity, names=JOINTS, t=0.0):
    msg = JointState(name=list(names), position=[float(v) for v in position],
                     velocity=[float(v) for v in velocity])
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
    return msg


def feed(probe, pub, commands, msgs, expected):
    """Publish ``msgs`` one by one, each after the command of the one before arrived,
    until ``expected`` commands in all."""
    for msg in msgs:
        n = len(commands)
        pub.publish(msg)
        probe.spin_until(lambda: len(commands) > n, 10.0, "a command")
    probe.spin_for(0.3)                 # nothing more comes
    assert len(commands) == expected


def damper_status(diagnostics):
    status = latest_status(diagnostics, "harvester_flap_damper: feedback")
    return None if status is None else values(status)


def test_one_command_per_sample_minus_k_y_clamped(nodes, probe):
    commands = probe.record(Float64, "/flap_moment")
    diagnostics = probe.record(DiagnosticArray, "/diagnostics")
    damper = nodes({"state": "alpha_dot", "gain": -6.05})
    assert "u_delta = -(-6.05) alpha_dot, |u_delta| <= 0.1" in damper.output
    assert "samples from /joint_states, commands on /flap_moment" in damper.output
    pub = feeder(probe)
    rates = [0.001, -0.0123456789, 0.02, -1e-9, 0.0]       # 0.02: 6.05 x 0.02 > 0.1
    msgs = [sample([0.3, 0.2, 0.1], [0.5, w, 0.7], t=k * 0.02) for k, w in enumerate(rates)]
    feed(probe, pub, commands, msgs, len(rates))
    expected = [min(max(6.05 * w, -0.1), 0.1) for w in rates]
    assert [m.data for _, m in commands] == expected          # exactly, clamped at 0.1
    assert math.copysign(1.0, commands[-1][1].data) == 1.0    # u of y = 0 is +0.0

    # refused samples: no command, counted; then a good one is commanded again
    bad = [sample([0.1, 0.2], [0.1, 0.2], names=["plunge", "flap"]),
           sample([0.1, 0.2, 0.3], [0.1, math.nan, 0.3]),
           sample([0.1, 0.2, 0.3], [0.1])]
    for msg in bad:
        pub.publish(msg)
    probe.spin_for(0.5)
    feed(probe, pub, commands, [sample([0, 0, 0], [0, 0.001, 0])], len(rates) + 1)
    assert "sample refused: joint_states has no joint 'pitch'" in damper.output
    probe.spin_until(lambda: (s := damper_status(diagnostics)) and s["samples"] == "9",
                     5.0, "the damper's counts")
    status = damper_status(diagnostics)
    assert {k: status[k] for k in ("commands", "clamped", "rejected", "state", "enabled")} == {
        "commands": "6", "clamped": "1", "rejected": "3", "state": "alpha_dot",
        "enabled": "true"}
    assert float(status["u_delta"]) == 6.05 * 0.001 and float(status["gain"]) == -6.05


def test_parameters_change_the_law_and_enabled_releases_the_flap(nodes, probe):
    commands = probe.record(Float64, "/flap_moment")
    nodes({})
    pub = feeder(probe)
    client = probe.parameters("/harvester_flap_damper")
    y = [0.05, 0.01, 0.002]
    feed(probe, pub, commands, [sample(y, [0, 0, 0])], 1)
    assert commands[-1][1].data == 0.2666 * 0.05               # the default law: -(-0.2666) xi

    assert all(r.successful for r in probe.set(client, state="delta", gain=2))   # an integer
    feed(probe, pub, commands, [sample(y, [0, 0, 0])], 2)
    assert commands[-1][1].data == -2.0 * 0.002

    (res,) = probe.set(client, enabled=False)
    assert res.successful
    probe.spin_until(lambda: len(commands) == 3, 5.0, "the release")
    assert commands[-1][1].data == 0.0
    for _ in range(3):
        pub.publish(sample(y, [0, 0, 0]))
    probe.spin_for(0.5)
    assert len(commands) == 3                                  # disabled: silent
    assert all(r.successful for r in probe.set(client, enabled=True, max_flap_moment=0.001))
    feed(probe, pub, commands, [sample(y, [0, 0, 0])], 4)
    assert commands[-1][1].data == -0.001


def test_descriptors_and_refusals(nodes, probe):
    nodes({})
    client = probe.parameters("/harvester_flap_damper")
    names = [spec.name for spec in PARAMETERS]
    described = probe.wait_future(client.describe_parameters(names)).descriptors
    for spec, desc in zip(PARAMETERS, described):
        assert desc.description == spec.description and desc.read_only == spec.read_only
        if spec.low is not None:
            (span,) = desc.floating_point_range
            assert (span.from_value, span.to_value) == (spec.low, spec.high)
    assert "xi, alpha, delta, xi_dot, alpha_dot, delta_dot" in described[0].additional_constraints

    refused = {"state": ("v", "state must be one of"), "gain": (2000.0, ""),
               "max_flap_moment": (0.0, "max_flap_moment must be > 0"),
               "target": ("/other", ""), "model": ("nrom", "")}
    for name, (value, words) in refused.items():
        (res,) = probe.set(client, **{name: value})
        assert not res.successful and res.reason and words in res.reason, (name, res)
    (res,) = probe.set(client, gain=math.nan)
    assert not res.successful and "out of range" in res.reason           # rclpy: NaN
    assert all(r.successful for r in probe.set(client, state="alpha", gain=1.5))
    (state, gain) = probe.wait_future(client.get_parameters(["state", "gain"])).values
    assert (state.string_value, gain.double_value) == ("alpha", 1.5)


def test_namespaces_pick_the_topics(nodes, probe):
    """In /wing1, for a harvester marching both models, fed by its NROM."""
    commands = probe.record(Float64, "/wing1/flap_moment")
    damper = nodes({"model": "nrom"}, extra=["-r", "__ns:=/wing1"])
    assert "samples from /wing1/nrom/joint_states, commands on /wing1/flap_moment" in damper.output
    feed(probe, feeder(probe, "/wing1/nrom/joint_states"), commands,
         [sample([0.1, 0, 0], [0, 0, 0])], 1)
    other = nodes({"target": "/wing2"}, ready="samples from /wing2/joint_states, commands on "
                  "/wing2/flap_moment")
    assert other.proc.poll() is None


@pytest.mark.parametrize("args, words", [
    (["-p", "state:=v"], "state must be one of"), (["-p", "gain:=1"], "write doubles"),
    (["-p", "max_flap_moment:=0.0"], "max_flap_moment must be > 0"),
    (["-p", "gain:=5000.0"], "gain"), (["-p", "target:=two words"], "gives no valid topic"),
    (["-p", "model:=both"], "model must be one of")])
def test_a_bad_configuration_is_one_line_and_exit_2(ros_env, tmp_path, args, words):
    out = subprocess.run([str(DAMPER), "--ros-args", *args], env=ros_env, cwd=tmp_path,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and words in out.stderr, out.stderr
    assert out.stderr.count("\n") == 1


def test_sigterm_stops_it_cleanly(ros_env, tmp_path):
    proc = NodeProcess(ros_env, {}, tmp_path, executable=DAMPER)
    wait_for(proc, "feedback u_delta")
    assert proc.stop(signal.SIGTERM) == 0, proc.output
