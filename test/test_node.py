"""Acceptance of the ``sim`` node and its run log, with real DDS.

The node runs as a subprocess on the test's own domain (loopback only); a probe node in
this process subscribes, changes parameters with rclpy's parameter client and calls the
services. Offline references come from the library (march.find_lco), not from the node.
"""
from __future__ import annotations

import math
import signal
import subprocess
import sys
import time
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from ros_harness import NodeProcess, latest_status, probe, start, values  # noqa: F401 (fixtures)

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from harvester_sim.model.system import V  # noqa: E402
from harvester_sim.ros.node import LCO_TAU  # noqa: E402

FAST = {"real_time_factor": 0.0, "sample_rate": 70.0, "log_path": ""}
"""As fast as possible; 70 samples per simulated second = one every 20 steps at U* = 7
(74 per cycle), so the sampled maximum is within 0.1 % of the true amplitude."""
SETTLE_TAU = 1500.0   # tau after a start or a change before the cycle is measured


@lru_cache(maxsize=None)
def offline_v(model: str, u_star: float, mounting: str = "plunge") -> float:
    """The offline lco voltage amplitude (march.find_lco, the paper's procedure)."""
    from harvester_sim.march import find_lco
    from harvester_sim.model import Harvester, nfom
    harvester = Harvester(mounting=mounting, chi=0.2, r=1.0)
    if model == "nfom":
        system = nfom(u_star, harvester=harvester)
    else:
        from harvester_sim.reduction import nrom
        system = nrom(u_star, harvester)
    result = find_lco(system)
    assert result.status == "converged"
    return result.v


def settled_after(lco: list, tau_min: float, **case):
    """The newest lco estimate that is settled, past tau_min and of the given case."""
    if not lco:
        return None
    v = values(lco[-1][1])
    ok = v.get("settled") == "true" and float(v["tau"]) >= tau_min
    ok = ok and all(v.get(k) == str(val) for k, val in case.items())
    return v if ok else None


def received_amplitude(probe, states: list, tau_min: float, count: int = 300) -> float:
    """max |v| over ``count`` received state samples at tau >= tau_min (whole cycles at
    70 Hz). Chosen by their simulated time, not by when they arrive: a subscriber may be
    far behind the node, and topics are not received in step with each other."""
    def after():
        return [m for _, m in states if m.effort[0] >= tau_min]
    samples = probe.spin_until(lambda: len(after()) >= count and after(), 30, "state samples")
    return max(abs(m.position[V]) for m in samples)


@pytest.mark.parametrize("model", ["nfom", "nrom", "both"])
def test_fast_run_settles_on_the_offline_limit_cycle(start, probe, model):
    names = ["nfom", "nrom"] if model == "both" else [model]
    prefix = {n: (f"/{n}" if model == "both" else "") for n in names}
    states = {n: probe.record(JointState, f"{prefix[n]}/state") for n in names}
    lcos = {n: probe.record(DiagnosticStatus, f"{prefix[n]}/lco") for n in names}
    start({**FAST, "model": model})
    for name in names:
        est = probe.spin_until(lambda: settled_after(lcos[name], SETTLE_TAU), 60,
                               f"a settled {name} cycle")
        expected = offline_v(name, 7.0)
        amplitude = received_amplitude(probe, states[name], float(est["tau"]))
        assert amplitude == pytest.approx(expected, rel=5e-3), (name, amplitude, expected)
        assert float(est["v"]) == pytest.approx(expected, rel=5e-3)
    if model == "both":  # the two models really are different systems, in lockstep
        assert offline_v("nrom", 7.0) != pytest.approx(offline_v("nfom", 7.0), rel=1e-2)


@pytest.mark.serial
def test_real_time_for_ten_seconds(start, probe):
    states = probe.record(JointState, "/state")
    clock = probe.record(Clock, "/clock")
    diag = probe.record(DiagnosticArray, "/diagnostics")
    start({"real_time_factor": 1.0, "sample_rate": 50.0, "log_path": ""})
    probe.spin_until(lambda: len(clock) > 10, 20, "/clock")
    probe.spin_for(1.0)
    first = len(states)
    clock_first = len(clock)
    woken = int(values(latest_status(diag, "harvester_sim: march"))["ticks"])
    window = 10.0
    probe.spin_for(window)
    # every sample due in the window arrived: one per instant k / 50, each at the first
    # step at or after its instant (the real-time rate is the drift check below)
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
                       for _, m in states[first:]])
    k = np.floor(stamps * 50.0 + 1e-6)
    late = stamps - k / 50.0                     # stamps are rounded to the nanosecond
    assert np.all(np.diff(k) == 1), np.unique(np.diff(k))
    assert np.all((late > -1e-9) & (late < 0.05 / (7.0 * 10.0))), late
    assert k.size >= 0.9 * 50.0 * window, k.size
    # simulated time against the probe's wall clock, on the messages with the least
    # transport delay at each end of the window
    ticks = [(t, m.clock.sec + 1e-9 * m.clock.nanosec) for t, m in clock[clock_first:]]
    early, late = ticks[:50], ticks[-50:]
    wall_offset = lambda pairs: min(t - s for t, s in pairs)  # noqa: E731
    drift = wall_offset(late) - wall_offset(early)
    status = latest_status(diag, "harvester_sim: march")
    v = values(status)
    step = float(v["step_seconds"])
    print(f"{k.size} samples in {window:g} s, drift {drift * 1e3:.3f} ms, node's largest lag "
          f"{float(v['max_lag_steps']):.3f} steps")
    assert abs(drift) <= step + 1e-3, (drift, step)    # 1 ms: transport and tick jitter
    # the node's own account: at every tick within one step of wall time x rate
    assert float(v["max_lag_steps"]) < 1.0
    assert v["missed_deadlines"] == "0"
    # one wake-up per sample (the markers ride on the sample ticks): 50 a second, not 200;
    # 1.1 s: the reports are a second apart
    assert int(v["ticks"]) - woken <= 50.0 * (window + 1.1) * 1.1, (int(v["ticks"]) - woken)
    assert float(v["achieved_real_time_factor"]) == pytest.approx(1.0, rel=0.02)


def test_parameter_changes_from_another_process(start, probe):
    states = probe.record(JointState, "/state")
    lco = probe.record(DiagnosticStatus, "/lco")
    diag = probe.record(DiagnosticArray, "/diagnostics")
    start(FAST)
    client = probe.parameters()
    probe.spin_until(lambda: settled_after(lco, SETTLE_TAU), 60, "a settled cycle at 7")

    (result,) = probe.set(client, u_star=7.5)
    assert result.successful, result.reason
    # the change applied at or before the first estimate that reports it
    first = probe.spin_until(lambda: next((values(m) for _, m in lco
                                           if values(m)["u_star"] == "7.5"), None), 10,
                             "the change applied")
    tau_change = float(first["tau"])
    est = probe.spin_until(lambda: settled_after(lco, tau_change + 2 * SETTLE_TAU, u_star=7.5),
                           60, "a settled cycle at 7.5")
    amplitude = received_amplitude(probe, states, float(est["tau"]))
    assert amplitude == pytest.approx(offline_v("nfom", 7.5), rel=5e-3)
    assert amplitude > 1.2 * offline_v("nfom", 7.0)       # it really moved

    (result,) = probe.set(client, mounting="pitch")
    assert result.successful, result.reason
    from harvester_sim.model import Harvester, jacobian
    margin = np.max(np.linalg.eigvals(jacobian(7.5, harvester=Harvester("pitch", 0.2, 1.0))).real)
    assert margin != pytest.approx(
        np.max(np.linalg.eigvals(jacobian(7.5, harvester=Harvester("plunge", 0.2, 1.0))).real))

    def pitch_model():
        s = latest_status(diag, "harvester_sim: nfom")
        return s is not None and values(s)["mounting"] == "pitch" and s
    status = probe.spin_until(pitch_model, 10, "the pitch-mounted model")
    assert float(values(status)["flutter_margin"]) == pytest.approx(margin, rel=1e-9)

    bad = {"u_star": [(math.nan, "u_star"), (50.0, "u_star"), ("fast", "type")],
           "r": [(0.0, "r")], "mounting": [("wing", "mounting")],
           "basis": [("bogus", "basis")], "log_path": [("/tmp/elsewhere.mcap", "read-only")],
           "model": [("nrom", "read-only")], "chi": [(True, "type")]}
    before = probe.wait_future(client.get_parameters(list(bad)))
    for name, cases in bad.items():
        for value, word in cases:
            (result,) = probe.set(client, **{name: value})
            assert not result.successful, (name, value)
            assert word in result.reason.lower() or word in result.reason, result.reason
    after = probe.wait_future(client.get_parameters(list(bad)))
    assert [p.string_value for p in after.values] == [p.string_value for p in before.values]
    assert [p.double_value for p in after.values] == [p.double_value for p in before.values]
    tau_now = float(values(lco[-1][1])["tau"])
    probe.spin_until(lambda: float(values(lco[-1][1])["tau"]) > tau_now, 10, "the march going on")


@pytest.mark.serial
def test_load_200_changes_at_50_per_second_with_three_subscribers(start, probe):
    subs = [probe.record(kind, topic, node=probe.extra_node(f"listener{i}"))
            for i, (kind, topic) in enumerate([(Float64, "/voltage"), (JointState, "/joint_states"),
                                               (JointState, "/state")])]
    diag = probe.record(DiagnosticArray, "/diagnostics")
    start({"real_time_factor": 1.0, "sample_rate": 50.0, "log_path": ""})
    client = probe.parameters()
    probe.spin_until(lambda: all(len(s) > 5 for s in subs), 20, "three subscribers fed")
    rng = np.random.default_rng(5)
    futures, last = [], {}
    t0 = time.monotonic()
    from rclpy.parameter import Parameter
    for i in range(200):
        if i % 10 == 9:
            change = {"u_star": 99.0}                                  # invalid
        else:
            name = ["u_star", "r", "chi", "mounting"][i % 4]
            value = {"u_star": float(rng.uniform(6.5, 8.0)), "r": float(rng.uniform(0.5, 2.0)),
                     "chi": float(rng.uniform(0.1, 0.5)),
                     "mounting": ["plunge", "pitch", "flap"][i % 3]}[name]
            change = {name: value}
        params = [Parameter(k, value=v) for k, v in change.items()]
        futures.append((change, client.set_parameters(params)))
        while time.monotonic() < t0 + (i + 1) / 50.0:
            probe.executor.spin_once(timeout_sec=0.002)
    accepted = 0
    for change, future in futures:
        result = probe.wait_future(future).results[0]
        if result.successful:
            accepted += 1
            last.update(change)
    assert accepted == 180
    counts = [len(s) for s in subs]
    probe.spin_for(2.5)
    assert all(len(s) - c >= 0.9 * 50 * 2.5 for s, c in zip(subs, counts))   # still fed
    v = values(latest_status(diag, "harvester_sim: march"))
    assert v["parameter_changes_accepted"] == v["parameter_changes_applied"] == str(accepted)
    assert v["missed_deadlines"] == "0"
    assert float(v["max_lag_steps"]) < 1.0
    for name, value in last.items():
        assert v[name] == str(value)                   # the march runs the last accepted case
    model = values(latest_status(diag, "harvester_sim: nfom"))
    assert model["u_star"] == str(last["u_star"]) and model["mounting"] == last["mounting"]


def test_pause_reset_and_divergence(start, probe):
    diag = probe.record(DiagnosticArray, "/diagnostics")
    clock = probe.record(Clock, "/clock")
    start({**FAST, "start_paused": True})
    client = probe.parameters()
    march = lambda: values(latest_status(diag, "harvester_sim: march"))  # noqa: E731
    probe.spin_until(lambda: latest_status(diag, "harvester_sim: march"), 10, "diagnostics")
    probe.spin_for(1.0)
    assert march()["paused"] == "true" and float(march()["tau"]) == 0.0 and not clock

    assert probe.call(SetBool, "/harvester_sim/pause", SetBool.Request(data=False)).success
    probe.spin_until(lambda: clock, 10, "the clock to run")
    (result,) = probe.set(client, divergence_bound=0.01)     # the growing cycle exceeds it
    assert result.successful
    def level(wanted):
        s = latest_status(diag, "harvester_sim: march")
        return s if s is not None and s.level == wanted else None
    status = probe.spin_until(lambda: level(DiagnosticStatus.ERROR), 20, "the divergence error")
    assert "diverged" in status.message
    tau_stop = float(values(status)["tau"])
    probe.spin_for(1.5)
    assert float(march()["tau"]) == tau_stop                  # stopped, still alive

    probe.set(client, divergence_bound=100.0)
    reply = probe.call(Trigger, "/harvester_sim/reset", Trigger.Request())
    assert reply.success
    def restarted():
        s = level(DiagnosticStatus.OK)
        return s is not None and float(values(s)["tau"]) > tau_stop + 100
    probe.spin_until(restarted, 20, "the march to restart")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_clean_shutdown_finishes_the_log(start, probe, tmp_path, sig):
    from mcap.reader import make_reader
    path = tmp_path / "runs" / "run.mcap"
    lco = probe.record(DiagnosticStatus, "/lco")
    diag = probe.record(DiagnosticArray, "/diagnostics")
    node = start({**FAST, "log_path": str(path)})
    client = probe.parameters()
    probe.spin_until(lambda: len(lco) >= 2, 20, "two lco estimates")
    (result,) = probe.set(client, u_star=7.25)
    assert result.successful
    probe.spin_until(lambda: values(lco[-1][1])["u_star"] == "7.25", 10, "the change applied")
    # flat out the estimates come every LCO_TAU, sooner than the first report (1 wall s)
    probe.spin_until(lambda: diag, 10, "a diagnostics report")
    assert node.stop(sig) == 0, node.output
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        counts = {summary.channels[c].topic: n
                  for c, n in summary.statistics.channel_message_counts.items()}
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        events = [m for _, c, m in reader.iter_messages(topics=["/parameter_events"])]
    for topic in ("/voltage", "/power", "/joint_states", "/state", "/lco", "/clock",
                  "/diagnostics"):
        assert counts.get(topic, 0) > 0, (topic, counts)
    assert counts["/voltage"] == counts["/state"] == counts["/power"] == counts["/joint_states"]
    assert len(events) == 2                                   # the initial values, one change
    assert events[1].log_time > 0 and events[1].log_time == events[1].publish_time
    config = meta["harvester_sim"]
    assert config["model"] == '"nfom"' and float(config["u_star"]) == 7.0
    assert "package_version" in config
    # an independent reader decodes every message; the samples are exactly those due:
    # one per instant k / sample_rate up to the last simulated time logged
    from rosbags.highlevel import AnyReader
    decoded, last, estimated = {}, 0, []
    with AnyReader([path]) as reader:
        for connection, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            decoded[connection.topic] = decoded.get(connection.topic, 0) + 1
            if connection.topic == "/clock":
                assert msg.clock.sec * 10**9 + msg.clock.nanosec == timestamp
            if connection.topic == "/lco":
                estimated.append(float({kv.key: kv.value for kv in msg.values}["tau"]))
            last = max(last, timestamp)
    assert decoded == counts
    assert counts["/voltage"] == math.floor(last * 1e-9 * FAST["sample_rate"] + 1e-6) + 1
    # as fast as possible an estimate comes at least every LCO_TAU (plus one tick's march)
    gaps = np.diff(estimated)
    assert len(estimated) >= 3 and gaps.max() < 1.5 * LCO_TAU, gaps


def test_a_namespace_moves_the_whole_harvester(start, probe):
    volts = probe.record(Float64, "/wing1/voltage")
    start({"log_path": ""}, extra=["-r", "__ns:=/wing1"])
    probe.spin_until(lambda: volts, 20, "/wing1/voltage")
    reply = probe.call(SetBool, "/wing1/harvester_sim/pause", SetBool.Request(data=True))
    assert reply.success and reply.message == "paused"


def test_bad_configuration_is_a_clear_error(ros_env, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    cases = [({"log_path": str(blocker / "run.mcap")}, "cannot write log"),
             ({"u_star": 50.0, "log_path": ""}, "u_star"),
             ({"mounting": "wing", "log_path": ""}, "mounting")]
    for params, text in cases:
        proc = NodeProcess(ros_env, params, tmp_path)
        try:
            proc.proc.wait(30)
        finally:
            rc = proc.stop()
        assert rc == 2, proc.output
        assert text in proc.output and "Traceback" not in proc.output
    # the CLI route is the same entry point
    out = subprocess.run([str(Path(sys.prefix) / "bin" / "harvester-sim"), "node", "--ros-args",
                          "-p", "u_star:=fast"], env=ros_env, cwd=tmp_path, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 2 and "double" in out.stderr and "Traceback" not in out.stderr
    # malformed --ros-args (an empty value needs quoting, -p "log_path:=''"): rcl's reason
    out = subprocess.run([str(Path(sys.prefix) / "bin" / "harvester-sim"), "node", "--ros-args",
                          "-p", "log_path:="], env=ros_env, cwd=tmp_path, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 2 and "sim: error:" in out.stderr and "Traceback" not in out.stderr
