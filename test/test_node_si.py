"""The node in SI (``units: si``): the follower rule of the SI pair, the samples in SI,
and the SI run against the paper run of the same case.

The SI factors come from harvester_sim.model.wing (checked against the derivation in
test/test_wing.py); here they are the bridge between two independent runs of the node.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ros_harness import NodeProcess, Probe

rclpy = pytest.importorskip("rclpy")

from harvester_sim.live import units  # noqa: E402
from harvester_sim.live.parameters import defaults  # noqa: E402
from harvester_sim.live.report import si_keys  # noqa: E402
from harvester_sim.logs.cdr import serialize  # noqa: E402
from harvester_sim.logs.reader import read_log  # noqa: E402
from harvester_sim.logs.resimulate import resimulate  # noqa: E402
from harvester_sim.model.system import DELTA, DELTA_DOT, XI, XI_DOT, V  # noqa: E402
from harvester_sim.ros import messages  # noqa: E402
from harvester_sim.ros.samples import TOPICS, SampleEncoder  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
WING_FILE = ROOT / "config" / "wind_tunnel_wing.yaml"
WING = {"semichord": 0.1, "omega_alpha": 25.0, "capacitance": 1e-7, "span": 0.5}
"""config/wind_tunnel_wing.yaml's wing: b omega_alpha = 2.5 m/s, 1/(omega_alpha C_p) = 4e5 ohm."""


# -- the samples in SI, ROS-free arithmetic against the messages ------------------------
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rows=st.integers(1, 5), mounting=st.sampled_from(["plunge", "pitch", "flap"]),
       u_star=st.floats(1.0, 20.0), chi=st.floats(0.01, 5.0), r=st.floats(1e-3, 1e3),
       data=st.data())
def test_si_samples_are_the_scaled_messages(rows, mounting, u_star, chi, r, data):
    """voltage, power and joint_states of an SI batch are the paper's messages of the
    states scaled column by column; P = V^2/R to rounding; state is the paper's."""
    full = np.array(data.draw(st.lists(st.lists(st.floats(-10, 10), min_size=V + 1,
                                                max_size=V + 1), min_size=rows, max_size=rows)))
    _check_si_samples(full, mounting, u_star, chi, r)


def test_si_power_is_v_times_v():
    """A voltage whose pow(v, 2) is not v * v (found by the property test above)."""
    full = np.zeros((1, V + 1))
    full[0, V] = 2.0651509011784324
    _check_si_samples(full, "plunge", 1.0, 1.0, 1.0)


def _check_si_samples(full, mounting, u_star, chi, r):
    rows = len(full)
    case = {**defaults(), **WING, "units": "si", "mounting": mounting, "u_star": u_star,
            "chi": chi, "r": r}
    scales = units.scales(case)
    resistance = r / (WING["omega_alpha"] * WING["capacitance"])
    assert scales.load_resistance == pytest.approx(resistance, rel=1e-12)
    tau, t = np.arange(rows) * 0.05, np.arange(rows) * 0.02
    encoder = SampleEncoder()
    si = encoder.encode(full, None, tau, t, chi, r, scales)
    paper = encoder.encode(full, None, tau, t, chi, r)
    for i, x in enumerate(full):
        scaled = scales.row * x
        assert si[0][i] == serialize(messages.Float64(data=scaled[V]))
        assert si[2][i] == serialize(messages.joint_states(scaled, float(t[i])))
        assert si[3][i] == paper[3][i]                          # state: the model's own
        # v * v, as messages.power: libm's pow(v, 2) may differ from it in the last bit
        assert si[1][i] == serialize(messages.Float64(data=scales.power * (x[V] * x[V])))
        assert scales.power * x[V] ** 2 == pytest.approx(scaled[V] ** 2 / resistance,
                                                         rel=1e-12, abs=1e-300)
    assert scales.row[XI] == WING["semichord"] and scales.row[DELTA] == 1.0
    assert scales.row[XI_DOT] == pytest.approx(WING["semichord"] * u_star * WING["omega_alpha"])
    assert scales.row[DELTA_DOT] == pytest.approx(u_star * WING["omega_alpha"])
    assert [topic for topic, _ in TOPICS] == ["voltage", "power", "joint_states", "state"]


# -- the parameters, on an in-process node ---------------------------------------------
@pytest.fixture
def node_of(ros_env, tmp_path):
    """node_of(units) -> an in-process paused HarvesterNode with the wind-tunnel wing."""
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    from harvester_sim.ros.node import HarvesterNode
    made = []

    def _make(unit: str):
        ctx = Context()
        rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]),
                   signal_handler_options=SignalHandlerOptions.NO,
                   args=["--ros-args", "--params-file", str(WING_FILE), "-p", "log_path:=''",
                         "-p", "start_paused:=true", "-p", "marker_rate:=0.0",
                         "-p", f"units:={unit}"])
        node = HarvesterNode(context=ctx)
        made.append((node, ctx))
        return node
    yield _make
    for node, ctx in made:
        node.close()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def _value(node, name):
    return node.get_parameter(name).value


def _range(node, name):
    (span,) = node.describe_parameter(name).floating_point_range
    return span.from_value, span.to_value


@pytest.mark.ros
def test_si_the_pair_set_is_flow_speed_and_load_resistance(node_of):
    from rclpy.parameter import Parameter
    node = node_of("si")
    # the file gives u_star 7 and r 1: U = 7 * 2.5 m/s, R = 4e5 ohm, shown
    assert _value(node, "flow_speed") == pytest.approx(17.5)
    assert _value(node, "load_resistance") == pytest.approx(4e5)
    assert _range(node, "flow_speed") == pytest.approx((2.5, 50.0))
    (result,) = node.set_parameters([Parameter("u_star", value=8.0)])
    assert not result.successful
    assert result.reason == "u_star follows flow_speed with units si: set flow_speed"
    (result,) = node.set_parameters([Parameter("r", value=2.0)])
    assert not result.successful and "set load_resistance" in result.reason
    assert node.accepted == 0
    results = node.set_parameters([Parameter("flow_speed", value=20.0),
                                   Parameter("load_resistance", value=8e5)])
    assert all(r.successful for r in results), results
    assert _value(node, "u_star") == pytest.approx(8.0) and _value(node, "r") == pytest.approx(2.0)
    (result,) = node.set_parameters([Parameter("u_star", value=_value(node, "u_star"))])
    assert not result.successful and "set flow_speed" in result.reason   # even unchanged
    node._tick()
    assert node.march.config["u_star"] == pytest.approx(8.0)
    assert node.samples.scales.flow_speed == pytest.approx(20.0)
    assert node.samples.scales.load_resistance == pytest.approx(8e5)
    (result,) = node.set_parameters([Parameter("flow_speed", value=60.0)])   # U* = 24
    assert not result.successful
    # omega_alpha keeps the set pair and moves the followers (and the ranges)
    (result,) = node.set_parameters([Parameter("omega_alpha", value=50.0)])
    assert result.successful, result.reason
    assert _value(node, "flow_speed") == 20.0 and _value(node, "u_star") == pytest.approx(4.0)
    assert _value(node, "r") == pytest.approx(4.0)
    assert _range(node, "flow_speed") == pytest.approx((5.0, 100.0))
    node._tick()
    assert node.march.config["u_star"] == pytest.approx(4.0)
    assert node.samples.scales.flow_speed == pytest.approx(20.0)


@pytest.mark.ros
def test_paper_the_pair_set_is_u_star_and_r(node_of):
    from rclpy.parameter import Parameter
    node = node_of("paper")
    assert node.samples.scales is None              # the paper's bytes, as before
    (result,) = node.set_parameters([Parameter("flow_speed", value=20.0)])
    assert not result.successful
    assert result.reason == "flow_speed follows u_star with units paper: set u_star"
    (result,) = node.set_parameters([Parameter("u_star", value=8.0)])
    assert result.successful and _value(node, "flow_speed") == pytest.approx(20.0)
    # flow_speed follows to 8 * 0.1 * 250 = 200 m/s, outside the old range [2.5, 50]
    (result,) = node.set_parameters([Parameter("omega_alpha", value=250.0)])
    assert result.successful, result.reason
    assert _value(node, "flow_speed") == pytest.approx(200.0) and _value(node, "u_star") == 8.0
    assert _range(node, "flow_speed") == pytest.approx((25.0, 500.0))
    assert _value(node, "load_resistance") == pytest.approx(1.0 / (250.0 * 1e-7))


@pytest.mark.ros
def test_lco_and_diagnostics_say_their_units(node_of):
    si, paper = node_of("si"), node_of("paper")
    march = {s.name: {kv.key: kv.value for kv in s.values} for s in si.diagnostic_statuses()}
    assert march["harvester_sim: march"]["units"] == "si"
    assert float(march["harvester_sim: march"]["flow_speed_m_s"]) == pytest.approx(17.5)
    assert float(march["harvester_sim: nfom"]["load_resistance_ohm"]) == pytest.approx(4e5)
    keys = {s.name: {kv.key for kv in s.values} for s in paper.diagnostic_statuses()}
    assert "units" in keys["harvester_sim: march"] and "flow_speed_m_s" not in keys[
        "harvester_sim: march"]
    estimate = {"alpha_deg": 5.0, "xi": 0.02, "v": 0.1, "period": 74.0, "omega": 0.085,
                "mean_power": 1e-3, "settled": True}
    keys = si_keys(si.values, {"u_star": 7.0, "chi": 0.2, "r": 1.0, "mounting": "plunge"}, estimate)
    assert keys["plunge_m"] == pytest.approx(0.002) and keys["period_s"] == pytest.approx(
        74.0 / (7.0 * 25.0))
    assert {"voltage_v", "mean_power_w", "flow_speed_m_s", "load_resistance_ohm"} <= set(keys)
    assert si_keys(paper.values, {"u_star": 7.0}, estimate) == {}


# -- start-up ------------------------------------------------------------------------------
@pytest.mark.ros
@pytest.mark.parametrize("extra, word", [
    (["-p", "units:=metric"], "units must be one of paper, si"),
    (["-p", "u_star:=7.0", "-p", "flow_speed:=9.0"], "disagree"),
    (["-p", "units:=si", "-p", "flow_speed:=500.0"], "u_star"),
], ids=["units", "pair", "range"])
def test_bad_units_at_start_is_one_line_and_exit_2(extra, word, ros_env, tmp_path):
    sim = Path(sys.prefix) / "bin" / "sim"
    out = subprocess.run([str(sim), "--ros-args", "-p", "log_path:=''", *extra], env=ros_env,
                         cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stdout + out.stderr
    lines = (out.stdout + out.stderr).strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sim: error: ") and word in lines[0], lines


# -- the SI run and the paper run of the same case ------------------------------------------
SAMPLES = 200
"""Samples of each run compared (4 simulated seconds at the default 50 Hz)."""


def _run(ros_env, tmp_path, unit: str) -> Path:
    """A paused node of the wind-tunnel wing, resumed as fast as possible until SAMPLES
    samples are out; its log."""
    from sensor_msgs.msg import JointState
    from std_srvs.srv import SetBool
    log = tmp_path / f"{unit}.mcap"
    node = NodeProcess(ros_env, {"units": unit, "real_time_factor": 0.0, "start_paused": True,
                                 "marker_rate": 0.0, "log_path": str(log)}, tmp_path,
                       extra=["--params-file", str(WING_FILE)])
    probe = None
    try:
        node.wait_started()
        probe = Probe(ros_env)
        joints = probe.record(JointState, "/joint_states")
        assert probe.call(SetBool, "/harvester_sim/pause", SetBool.Request(data=False)).success
        probe.spin_until(lambda: len(joints) >= SAMPLES, 60.0, f"{SAMPLES} samples")
    finally:
        if probe is not None:
            probe.close()
        assert node.stop() == 0, node.output
    return log


def _series(log, topic: str, field: str) -> dict:
    return {ns: np.array(getattr(msg, field), dtype=float) for ns, msg in log.decode(topic)}


@pytest.mark.ros
def test_si_run_is_the_paper_run_in_si(ros_env, tmp_path):
    si_log = read_log(_run(ros_env, tmp_path, "si"))
    paper_log = read_log(_run(ros_env, tmp_path, "paper"))
    config = si_log.config
    assert config["units"] == "si" and paper_log.config["units"] == "paper"
    assert config["flow_speed"] == pytest.approx(17.5) and config["span"] == 0.5
    scales = units.scales(config)
    # P = V^2/R on every logged sample of the SI run
    volts = {ns: float(m.data) for ns, m in si_log.decode("/voltage")}
    watts = {ns: float(m.data) for ns, m in si_log.decode("/power")}
    assert len(volts) >= SAMPLES and volts.keys() == watts.keys()
    assert max(abs(v) for v in volts.values()) > 1e-3        # the transducer works
    resistance = config["load_resistance"]
    for ns, v in volts.items():
        assert watts[ns] == pytest.approx(v * v / resistance, rel=1e-12, abs=1e-300), ns
    # within the SI run: joint_states and voltage are its own states scaled, exactly
    si_state = _series(si_log, "/state", "position")
    for topic, field, cols in (("/joint_states", "position", slice(XI, DELTA + 1)),
                               ("/joint_states", "velocity", slice(XI_DOT, DELTA_DOT + 1))):
        si = _series(si_log, topic, field)
        assert si.keys() == si_state.keys()
        for ns, got in si.items():
            assert np.array_equal(got, scales.row[cols] * si_state[ns][cols]), (field, ns)
    assert all(volts[ns] == scales.row[V] * si_state[ns][V] for ns in volts)
    # against the paper run: the same motion, sample by sample, after conversion (two
    # runs of the march agree to rounding: 1e-9 of each coordinate's amplitude)
    paper_state = _series(paper_log, "/state", "position")
    stamps = sorted(si_state.keys() & paper_state.keys())
    assert len(stamps) >= SAMPLES
    for field, cols in (("position", slice(XI, DELTA + 1)),
                        ("velocity", slice(XI_DOT, DELTA_DOT + 1))):
        si, paper = _series(si_log, "/joint_states", field), _series(
            paper_log, "/joint_states", field)
        got = np.array([si[ns] for ns in stamps])
        expected = scales.row[cols] * np.array([paper[ns] for ns in stamps])
        amplitude = np.abs(expected).max(axis=0)
        assert np.all(amplitude > 0.0)
        assert np.all(np.abs(got - expected) <= 1e-9 * amplitude), field
    # the offline tools read the SI log's states, which are the model's: resimulate
    # reproduces it as it does a paper log
    result = resimulate(si_log)
    assert result["max_abs_diff"] <= 1e-9 and not result["models"]["nfom"]["unmatched"]
    assert result["models"]["nfom"]["compared"] == len(si_state)
