"""The ``flap_damper`` node between processes, with real DDS: the damper (and, for the
acceptance, the sim node) as subprocesses on the test's own domain, a probe node in this
process. First the damper alone, fed samples by the probe: one command per sample, the
arithmetic, clamping, refusals, parameters, namespaces, exits."""
from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from harvester_sim.control.flap_law import FlapLaw, march_loop
from harvester_sim.linear.closed_loop import FlapFeedback, closed_loop_flutter
from harvester_sim.march import find_lco, initial_state, integrate
from harvester_sim.model import nfom
from ros_harness import (  # noqa: F401
    NodeProcess,
    check_descriptors,
    latest_status,
    nodes,
    probe,  # (fixtures)
    values,
)

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from harvester_sim.ros.flap_damper import PARAMETERS  # noqa: E402

DAMPER = Path(sys.prefix) / "bin" / "flap_damper"
JOINTS = ["plunge", "pitch", "flap"]


def start_damper(nodes, params=None, ready="feedback u_delta", extra=()):
    return nodes(params or {}, executable=DAMPER, ready=ready, extra=extra)


def feeder(probe, topic="/joint_states"):
    """A publisher of samples on ``topic``, once matched both ways: this writer to the
    damper's reader, and that reader to this writer (the damper's diagnostics count it;
    a sample sent before the reader knows the writer waits for a heartbeat, 3 s)."""
    pub = probe.node.create_publisher(JointState, topic, 10)
    diagnostics = probe.record(DiagnosticArray, "/diagnostics")
    probe.spin_until(lambda: pub.get_subscription_count() > 0
                     and (s := damper_status(diagnostics)) and s["sample_publishers"] == "1",
                     15.0, f"the damper subscribed to {topic}")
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
    damper = start_damper(nodes, {"state": "alpha_dot", "gain": -6.05})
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
    for msg in bad:                     # one at a time: the damper keeps the newest only
        pub.publish(msg)
        probe.spin_for(0.3)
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
    start_damper(nodes)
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
    start_damper(nodes)
    client = probe.parameters("/harvester_flap_damper")
    described = check_descriptors(probe, client, PARAMETERS)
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
    damper = start_damper(nodes, {"model": "nrom"}, extra=["-r", "__ns:=/wing1"])
    assert "samples from /wing1/nrom/joint_states, commands on /wing1/flap_moment" in damper.output
    feed(probe, feeder(probe, "/wing1/nrom/joint_states"), commands,
         [sample([0.1, 0, 0], [0, 0, 0])], 1)
    start_damper(nodes, {"target": "/wing2"}, extra=["-r", "__ns:=/wing1"],
                 ready="samples from /wing2/joint_states, commands on /wing2/flap_moment")
    start_damper(nodes, {"target": "/"}, extra=["-r", "__ns:=/wing1"],
                 ready="samples from /joint_states, commands on /flap_moment")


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
    proc.wait_for("feedback u_delta")
    assert proc.stop(signal.SIGTERM) == 0, proc.output


# -- the acceptance: the loop closed through DDS around the live harvester ---------------

K_BEST = PARAMETERS[1].default             # on xi, the node's default law
SAMPLE_RATE, OMEGA_ALPHA = 50.0, 10.0      # the sim node's defaults
RTF = 0.5                                  # real_time_factor of the damped runs (see below)
SPAN = 1000.0                              # tau of each damped phase (29 wall s at U* ~ 6.9)
WINDOW = 200.0                             # tau over which an amplitude is read


@pytest.fixture(scope="module")
def prediction():
    """The library's answers for the default harvester and the default law."""
    boundary = closed_loop_flutter(
        nfom, FlapFeedback({"xi": K_BEST}, SAMPLE_RATE, 1.0, OMEGA_ALPHA), 6.0, 8.0)
    below, above = boundary.u_star - 0.1, boundary.u_star + 0.1
    static = march_loop(nfom(above), FlapLaw("xi", K_BEST), 4000.0).x[-1]   # settled
    return {"u_star_f": boundary.u_star, "omega_f": boundary.omega, "below": below,
            "above": above, "open_lco_below": find_lco(nfom(below)),
            "open_lco_7": find_lco(nfom(7.0)), "static_alpha_above": float(static[1])}


def tau_alpha(states, t0=-math.inf, t1=math.inf):
    """(tau, alpha) of the recorded /state samples with t0 <= tau < t1."""
    got = np.array([(m.effort[0], m.position[1]) for _, m in states])
    return got[(got[:, 0] >= t0) & (got[:, 0] < t1)].T


def amplitude(states, t0, t1):
    return float(abs(tau_alpha(states, t0, t1)[1]).max())


def until_tau(probe, states, tau, wall):
    probe.spin_until(lambda: states and states[-1][1].effort[0] >= tau, wall, f"tau {tau:.0f}")


def delays(states, inputs, u_star, since):
    """Latency of the loop in samples: for each sample since tau ``since``, from its tau to
    the tau from which the harvester applied the command computed from it (found on
    /inputs by its value, which the probe recomputes with the damper's law)."""
    law = FlapLaw("xi", K_BEST)
    applied = {}
    for _, m in inputs:
        record = dict(zip(m.name, m.position))
        applied.setdefault(record["flap_moment"], m.effort[0])
    period = u_star * OMEGA_ALPHA / SAMPLE_RATE
    out = []
    for _, m in states:
        tau = m.effort[0]
        u = law.command(m.position[0])[0]
        if tau >= since and u in applied and applied[u] >= tau:
            out.append((applied[u] - tau) / period)
    return out


@pytest.mark.slow
@pytest.mark.serial
def test_the_damper_closes_the_loop_through_dds(nodes, probe, prediction, tmp_path):
    """At half real time (a sample is 40 ms of wall time, so the loop's latency stays a
    fraction of a sample, as the analysis assumes, even when the machine is busy): below the
    predicted closed-loop boundary the pitch motion decays with the damper; above it, it
    grows, onto the static deflection the cubic spring holds (the boundary is a divergence);
    at U* = 7 the damper leaves no power to harvest. Then the same harvester without the
    damper, as fast as possible: it grows to the open-loop limit cycle below the boundary
    and harvests the open-loop power at 7. The damped run's log, commands included, is
    marched again offline to rounding."""
    p = prediction
    states = probe.record(JointState, "/state", depth=10000)
    inputs = probe.record(JointState, "/inputs", depth=10000)
    power = probe.record(Float64, "/power", depth=10000)
    log = tmp_path / "damped.mcap"
    sim = nodes({"u_star": p["below"], "real_time_factor": RTF, "start_paused": True,
                 "log_path": str(log)})
    damper = start_damper(nodes)
    diagnostics = probe.record(DiagnosticArray, "/diagnostics")
    probe.spin_until(lambda: (s := damper_status(diagnostics)) and s["sample_publishers"] == "1"
                     and s["command_subscribers"] == "1"
                     and probe.matched("/state", "/inputs", "/power")(),
                     20.0, "the damper connected both ways, the probe to the harvester")
    assert probe.call(SetBool, "/harvester_sim/pause", SetBool.Request(data=False)).success
    wall = time.monotonic()
    # the loop is closed from the first command the harvester applies
    t0 = probe.spin_until(lambda: next((m.effort[0] for _, m in inputs
                                        if dict(zip(m.name, m.position))["flap_moment"]), None),
                          10.0, "the first command applied")
    until_tau(probe, states, t0 + SPAN, 90.0)
    first = amplitude(states, t0, t0 + WINDOW)
    last = amplitude(states, t0 + SPAN - WINDOW, t0 + SPAN)
    d = delays(states, inputs, p["below"], t0)
    # a command that a newer one replaces before the harvester's next step is never
    # applied (several samples in one tick when the machine is busy): fresher, not late
    applied = len(d) / (SPAN / (p["below"] * OMEGA_ALPHA / SAMPLE_RATE))
    assert applied > 0.5
    mean_delay = float(np.mean(d))
    linear = {delay: _slowest(p["below"], delay) for delay in (0.0, mean_delay, 1.0)}
    starts = t0 + np.arange(WINDOW, SPAN - WINDOW, WINDOW)
    rate = np.polyfit(starts, np.log([amplitude(states, t, t + WINDOW) for t in starts]), 1)[0]
    print(f"\nU*_F = {p['u_star_f']:.6f}; at U* = {p['below']:.6f} with the damper: |alpha| "
          f"{np.degrees(first):.4f} -> {np.degrees(last):.5f} deg over {SPAN:g} tau from the first "
          f"command (tau {t0:.2f}), decay rate "
          f"{rate:.5f}/tau (linear loop: {linear[0.0]:.5f} at no delay, {linear[mean_delay]:.5f} "
          f"at the mean delay, {linear[1.0]:.5f} at one sample); delay "
          f"{mean_delay:.3f} samples (min {min(d):.3f}, max {max(d):.3f}, "
          f"{np.mean(np.array(d) > 1.0) * 100:.2f} % over one; {applied * 100:.0f} % of the "
          f"commands applied, the rest replaced first); {time.monotonic() - wall:.1f} "
          f"wall s")
    assert np.percentile(d, 95) <= 1.0, d           # the analysis allows one sample
    assert closed(probe, diagnostics), "the loop was open: the damper fell silent"
    assert last < 0.2 * first
    # at least as fast as the one-sample loop the boundary was computed for (a fit over a
    # few windows, mixed with a real mode of similar rate, so no closer bound)
    assert rate <= linear[1.0]

    # above the boundary: from the initial condition again
    client = probe.parameters()
    assert all(r.successful for r in probe.set(client, u_star=p["above"]))
    reset = probe.call(Trigger, "/harvester_sim/reset", Trigger.Request())
    assert reset.success
    seen = len(inputs)
    t_reset = probe.spin_until(lambda: next((m.effort[0] for _, m in inputs[seen - 5:]
                                             if dict(zip(m.name, m.position))["reset"]), None),
                               10.0, f"the reset on /inputs (after {inputs[-3:]})")
    until_tau(probe, states, t_reset + SPAN, 90.0)
    start_amp = amplitude(states, t_reset, t_reset + WINDOW)
    tau, alpha = tau_alpha(states, t_reset + SPAN - WINDOW, t_reset + SPAN)
    mean_above = float(np.mean(delays(states, inputs, p["above"], t_reset)))
    expected = offline_after_reset(p["above"], states, inputs, t_reset, mean_above)
    print(f"at U* = {p['above']:.6f} with the damper: |alpha| {np.degrees(start_amp):.4f} -> "
          f"{np.degrees(abs(alpha).max()):.4f} deg; mean over the last {WINDOW:g} tau "
          f"{np.degrees(alpha.mean()):.5f} deg (the offline loop at the mean delay, {mean_above:.3f} "
          f"samples: "
          f"{np.degrees(expected):.5f}), settling on the static deflection "
          f"{np.degrees(p['static_alpha_above']):.5f} deg; peak-to-peak "
          f"{np.degrees(np.ptp(alpha)):.2e} deg")
    assert closed(probe, diagnostics), "the loop was open: the damper fell silent"
    assert abs(alpha).max() > 10 * start_amp
    # the offline loop holds the mean delay, the live one's varies from 0 to about a
    # sample; over 1000 tau of growth that spread moved the mean by up to 0.8 % (5 runs)
    assert alpha.mean() == pytest.approx(expected, rel=0.02)

    # U* = 7: what the damper leaves to harvest
    assert all(r.successful for r in probe.set(client, u_star=7.0))
    n = len(power)
    probe.spin_for(300.0 / (7.0 * OMEGA_ALPHA * RTF))
    damped_power = float(np.mean([m.data for _, m in power[n + len(power[n:]) // 3:]]))
    assert sim.stop() == 0 and damper.stop() == 0
    replay = subprocess.run([str(Path(sys.prefix) / "bin" / "harvester-sim"), "resimulate",
                             str(log), "--json"], capture_output=True, text=True, timeout=120)
    assert replay.returncode == 0, replay.stdout + replay.stderr
    replayed = json.loads(replay.stdout)

    # without the damper, as fast as possible (no loop, so no latency to respect)
    # started paused, and resumed once the probe hears it: as fast as possible, the
    # first WINDOW of tau passes in less time than discovery takes
    lco = probe.record(DiagnosticStatus, "/lco")
    probe.spin_until(probe.matched("/state", count=0), 10.0, "the damped harvester gone")
    states.clear()
    nodes({"u_star": p["below"], "real_time_factor": 0.0, "log_path": "", "start_paused": True})
    probe.spin_until(probe.matched("/state", "/lco"), 20.0, "the probe matched to the harvester")
    assert probe.call(SetBool, "/harvester_sim/pause", SetBool.Request(data=False)).success
    open_below = _settled(probe, lco, p["below"])
    growth = amplitude(states, 0, WINDOW)
    assert all(r.successful for r in probe.set(probe.parameters(), u_star=7.0))
    open_7 = _settled(probe, lco, 7.0)
    print(f"without: at U* = {p['below']:.6f} |alpha| {np.degrees(growth):.4f} deg -> LCO "
          f"{float(open_below['alpha_deg']):.4f} deg (offline {p['open_lco_below'].alpha_deg:.4f});"
          f" at U* = 7 mean power {float(open_7['mean_power']):.4e} (offline "
          f"{p['open_lco_7'].mean_power:.4e}), with the damper {damped_power:.3e}; the damped "
          f"log marched again: max |diff| {replayed['max_abs_diff']:.2e}")
    assert float(open_below["alpha_deg"]) == pytest.approx(p["open_lco_below"].alpha_deg, rel=2e-3)
    assert float(open_7["mean_power"]) == pytest.approx(p["open_lco_7"].mean_power, rel=5e-3)
    assert damped_power < 1e-3 * float(open_7["mean_power"])


def offline_after_reset(u_star, states, inputs, t_reset, delay) -> float:
    """The offline loop's mean alpha over the last WINDOW of SPAN tau after the reset at
    ``t_reset``, as the live one ran: the reset falls between two samples, so until the
    first sample after it the command held from before the reset acts on the initial
    state; from that sample on the loop at ``delay``."""
    system = nfom(u_star)
    dt = 0.05
    first = min(m.effort[0] for _, m in states if m.effort[0] > t_reset)
    held = [dict(zip(m.name, m.position))["flap_moment"] for _, m in inputs
            if m.effort[0] <= t_reset][-1]
    lead = round((first - t_reset) / dt)
    x0 = initial_state(system)
    if lead:
        x0 = integrate(system, x0, lead, dt, lead, inputs=[0.0, held])[0]
    history = march_loop(system, FlapLaw("xi", K_BEST), SPAN - lead * dt, delay=delay, x0=x0)
    return float(history.column("alpha")[history.tau >= SPAN - WINDOW - lead * dt].mean())


def closed(probe, diagnostics) -> bool:
    """The harvester never timed the flap command out (the damper never fell silent for
    command_timeout, as it can on a machine that stalls a process for half a second)."""
    n = len(diagnostics)
    probe.spin_until(lambda: len(diagnostics) > n + 1, 5.0, "the harvester's diagnostics")
    status = latest_status(diagnostics, "harvester_sim: inputs")
    return values(status)["flap_moment_timeouts"] == "0"


def _slowest(u_star, delay):
    """Largest real part of the linear loop's spectrum (the default law, ``delay``)."""
    law = FlapFeedback({"xi": K_BEST}, SAMPLE_RATE, delay, OMEGA_ALPHA)
    return float(law.spectrum(nfom(u_star)).real.max())


def _settled(probe, lco, u_star, timeout=60.0):
    """The first settled estimate of the harvester at ``u_star``."""
    return probe.spin_until(lambda: next((v for _, m in reversed(lco) if (v := values(m))
                                          and float(v["u_star"]) == u_star
                                          and v["settled"] == "true"), None),
                            timeout, f"a settled cycle at U* = {u_star}")
