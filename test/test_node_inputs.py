"""The node as a plant: gust and flap_moment commands from another process.

The node runs as a subprocess (test/ros_harness.py); a probe in this process publishes
the commands and reads the states, /inputs and /diagnostics. The reference for a step gust
is the exact linear plant (linear.response.linear_march: e^{A dt} with the input held),
not the node's Heun march.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from ros_harness import latest_status, probe, start, values  # noqa: F401 (fixtures)

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from harvester_sim.linear.response import linear_march  # noqa: E402
from harvester_sim.march import initial_state  # noqa: E402
from harvester_sim.model import Harvester, nfom  # noqa: E402
from harvester_sim.model.system import GUST, V  # noqa: E402

FAST = {"real_time_factor": 0.0, "sample_rate": 50.0, "log_path": ""}
INPUTS = "harvester_sim: inputs"


def record_of(msg) -> dict:
    """An /inputs message as {label: value} (tau under "tau")."""
    return {**dict(zip(msg.name, msg.position)), "tau": msg.effort[0]}


def publisher(probe, topic):
    pub = probe.node.create_publisher(Float64, topic, 10)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 10, f"the node on {topic}")
    return pub


def inputs_status(diag):
    status = latest_status(diag, INPUTS)
    return None if status is None else (status, values(status))


def test_a_step_gust_gives_the_offline_gust_response(start, probe):
    """Below flutter (U* = 6) a gust step published while the node runs: the voltage
    follows the exact linear response of the model to the same held input, started at the
    step the node reports on /inputs (the free decay from the initial condition included:
    the plant is linear at these amplitudes)."""
    states = probe.record(JointState, "/state", depth=10000)
    inputs = probe.record(JointState, "/inputs")
    start({**FAST, "u_star": 6.0, "command_timeout": 0.0})
    gust = publisher(probe, "/gust")
    probe.spin_until(lambda: states and states[-1][1].effort[0] > 20.0, 20, "the march")
    amplitude = 0.001             # small: the cubic pitch spring stays negligible (0.005: 3.5 %)
    gust.publish(Float64(data=amplitude))
    applied = probe.spin_until(lambda: next((record_of(m) for _, m in inputs
                                             if record_of(m)["gust"] == amplitude), None),
                               10, "the gust applied")
    k0, span = int(applied["step"]), 300.0
    dt = 0.05
    probe.spin_until(lambda: states[-1][1].effort[0] > applied["tau"] + span, 30,
                     f"{span} tau of response")
    system = nfom(6.0, harvester=Harvester("plunge", 0.2, 1.0))
    n = k0 + int(span / dt)
    u = np.zeros((n, system.inputs))
    u[k0:, GUST] = amplitude
    x0 = initial_state(system)
    expected = np.vstack([x0, linear_march(system, x0, u, dt)])
    got = [(round(m.effort[0] / dt), m.position[V]) for _, m in states
           if applied["tau"] - 20.0 <= m.effort[0] <= applied["tau"] + span]
    steps = np.array([k for k, _ in got])
    v = np.array([x for _, x in got])
    reference = expected[steps, V]
    assert steps.size > 200, steps.size         # samples every 1.2 tau
    error = np.max(np.abs(v - reference)) / np.max(np.abs(reference))
    print(f"step gust {amplitude}: {steps.size} samples, max |v| {np.max(np.abs(reference)):.4g}, "
          f"largest voltage difference {100 * error:.4f} % of it")
    assert error < 5e-3
    # the gust really drove it: without it the decay alone is far from the samples
    free = np.vstack([x0, linear_march(system, x0, np.zeros_like(u), dt)])
    assert np.max(np.abs(v - free[steps, V])) > 0.5 * np.max(np.abs(reference))


def test_a_silent_command_returns_to_zero_after_the_timeout(start, probe):
    diag = probe.record(DiagnosticArray, "/diagnostics")
    inputs = probe.record(JointState, "/inputs")
    start({"real_time_factor": 1.0, "log_path": "", "command_timeout": 0.3, "u_star": 6.0})
    flap = publisher(probe, "/flap_moment")
    flap.publish(Float64(data=0.05))
    probe.spin_until(lambda: any(record_of(m)["flap_moment"] == 0.05 for _, m in inputs), 10,
                     "the flap moment applied")
    warned = probe.spin_until(lambda: (s := inputs_status(diag)) and s[0].level == DiagnosticStatus.WARN and s, 5,
                              "the timeout WARN")
    assert "flap_moment silent" in warned[0].message, warned[0].message
    assert warned[1]["flap_moment"] == "0.0" and warned[1]["flap_moment_timeouts"] == "1"
    assert record_of(inputs[-1][1])["flap_moment"] == 0.0 or probe.spin_until(
        lambda: record_of(inputs[-1][1])["flap_moment"] == 0.0, 5, "the march told")
    client = probe.parameters()
    for name, value, word in (("gust_model", "storm", "none, dryden"),
                              ("gust_seed", -1, "out of range"),
                              ("gust_seed", 1.5, "type"),
                              ("command_timeout", math.nan, "out of range"),
                              ("max_gust", 2.0, "out of range"),
                              ("gust_length_scale", 0.0, "out of range")):
        (result,) = probe.set(client, **{name: value})
        assert not result.successful and word in result.reason, (name, result.reason)
    flap.publish(Float64(data=0.02))
    cleared = probe.spin_until(lambda: (s := inputs_status(diag)) and s[0].level == DiagnosticStatus.OK and s, 5,
                               "the WARN cleared")
    assert cleared[1]["flap_moment"] == "0.02" and cleared[1]["flap_moment_received"] == "2"
    again = probe.spin_until(lambda: (s := inputs_status(diag)) and s[0].level == DiagnosticStatus.WARN and s, 5,
                             "the second timeout WARN")      # a command after a timeout times out
    assert again[1]["flap_moment"] == "0.0" and again[1]["flap_moment_timeouts"] == "2"


def test_the_new_parameters_have_typed_ranged_descriptors():
    from rcl_interfaces.msg import ParameterType

    from harvester_sim.live.parameters import BY_NAME
    from harvester_sim.ros.descriptors import descriptor
    seed = descriptor(BY_NAME["gust_seed"])
    assert seed.type == ParameterType.PARAMETER_INTEGER
    assert (seed.integer_range[0].from_value, seed.integer_range[0].to_value) == (0, 2**31 - 1)
    for name in ("command_timeout", "max_gust", "max_flap_moment", "gust_intensity",
                 "gust_length_scale"):
        d = descriptor(BY_NAME[name])
        assert d.type == ParameterType.PARAMETER_DOUBLE and d.floating_point_range, name
    assert "none, dryden" in descriptor(BY_NAME["gust_model"]).additional_constraints


def test_non_finite_commands_are_refused_and_beyond_limits_clamped(start, probe):
    diag = probe.record(DiagnosticArray, "/diagnostics")
    inputs = probe.record(JointState, "/inputs")
    start({**FAST, "u_star": 6.0, "command_timeout": 0.0, "max_gust": 0.02})
    gust, flap = publisher(probe, "/gust"), publisher(probe, "/flap_moment")
    for value in (0.01, math.nan, math.inf, -math.inf):
        gust.publish(Float64(data=value))
    for value in (math.nan, 0.5, -0.05):          # 0.5 beyond max_flap_moment 0.1
        flap.publish(Float64(data=value))
    gust.publish(Float64(data=-1.0))                # beyond max_gust 0.02

    def counted():
        s = inputs_status(diag)
        return s and s[1]["gust_received"] == "2" and s[1]["flap_moment_received"] == "2" and s
    status, v = probe.spin_until(counted, 10, "the commands counted")
    assert (v["gust_refused"], v["gust_clamped"]) == ("3", "1")
    assert (v["flap_moment_refused"], v["flap_moment_clamped"]) == ("1", "1")
    assert float(v["gust"]) == -0.02 and float(v["flap_moment"]) == -0.05
    applied = probe.spin_until(lambda: inputs and record_of(inputs[-1][1]), 5, "inputs")
    probe.spin_until(lambda: (r := record_of(inputs[-1][1]))["gust"] == -0.02
                     and r["flap_moment"] == -0.05, 5, "the clamped command applied")
    marched = [record_of(m) for _, m in inputs]
    assert all(math.isfinite(r["gust"]) and math.isfinite(r["flap_moment"]) for r in marched)
    assert all(abs(r["gust"]) <= 0.02 and abs(r["flap_moment"]) <= 0.1 for r in marched)
    assert applied
    march = values(latest_status(diag, "harvester_sim: march"))
    assert march["internal_errors"] == "0"
