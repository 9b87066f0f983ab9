"""The ``mppt`` node between processes, with real DDS: the sim node and the tracker run as
subprocesses on the test's own domain, a probe node in this process watches the
harvester's estimates, the tracker's topics and /diagnostics. The optimum comes from the
library (``optimum_load``), never from the tracker."""
from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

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
from std_msgs.msg import Float64  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402

from harvester_sim.ros.mppt import PARAMETERS  # noqa: E402

MPPT = Path(sys.prefix) / "bin" / "mppt"
HARVESTER = {"model": "both", "mounting": "plunge", "chi": 1.0, "u_star": 7.0, "r": 0.3,
             "real_time_factor": 0.0, "start_paused": True}
"""The acceptance case: plunge, chi = 1, U* = 7, from r = 0.3, as fast as possible; paused
until the tracker is attached, so that simulated time counts from the start of both."""
SETTLE_TAU = 1000.0   # tau after a change of r before the test reads the estimates of it


def tracker_status(diagnostics):
    status = latest_status(diagnostics, "harvester_mppt: tracker")
    return None if status is None else values(status)


def usable(lco, u_star):
    """The harvester's own settled estimates at ``u_star``, each at least SETTLE_TAU after
    the first estimate of its r since r last changed: [(tau, r, mean_power)]."""
    out, r, since = [], None, None
    for _, msg in lco:
        v = values(msg)
        if float(v["u_star"]) != u_star:
            continue
        tau = float(v["tau"])
        if float(v["r"]) != r:
            r, since = float(v["r"]), tau
        if v["settled"] == "true" and "mean_power" in v and tau >= since + SETTLE_TAU:
            out.append((tau, r, float(v["mean_power"])))
    return out


def reached(estimates, best):
    """tau from which every later estimate is within 0.1 % of the optimum power, and them."""
    within = [abs(p / best["mean_power"] - 1) < 1e-3 for _, _, p in estimates]
    k = len(within)
    while k > 0 and within[k - 1]:
        k -= 1
    return (estimates[k][0] if k < len(estimates) else None), estimates[k:]


def hold(probe, diagnostics, lco, u_star, count=6, timeout=240.0):
    """Until the tracker holds at ``u_star`` and ``count`` more estimates came."""
    probe.spin_until(lambda: (s := tracker_status(diagnostics)) and s.get("state") == "holding"
                     and float(s["u_star"]) == u_star, timeout, f"the tracker holding at {u_star}")
    n = len(lco)
    probe.spin_until(lambda: len(lco) >= n + count, 30.0, "more estimates")


def tracked(probe, diagnostics, lco, optimum):
    """Once the tracker holds at the optimum's U*: the tau from which the harvester's
    settled power stays within 0.1 % of the optimum, and those estimates (at least 5, all
    with r inside the band)."""
    hold(probe, diagnostics, lco, optimum["u_star"])
    tau, after = reached(usable(lco, optimum["u_star"]), optimum)
    assert tau is not None and len(after) >= 5, usable(lco, optimum["u_star"])
    band = optimum["band"]
    assert all(band["r_low"] <= r <= band["r_high"] for _, r, _ in after)
    return tau, after


@pytest.mark.slow
def test_tracks_the_optimum_and_follows_a_new_u_star(nodes, probe, tmp_path, optima):
    log = tmp_path / "mppt.mcap"
    sim = nodes({**HARVESTER, "log_path": str(log)})
    lco = probe.record(DiagnosticStatus, "/nfom/lco")
    rs = probe.record(Float64, "/mppt/r")
    powers = probe.record(Float64, "/mppt/mean_power")
    diagnostics = probe.record(DiagnosticArray, "/diagnostics")
    tracker = nodes({}, executable=MPPT, ready="attached to /harvester_sim")
    assert "estimates on /nfom/lco" in tracker.output
    # every change of r is recorded only once the probe has matched the tracker's topic
    probe.spin_until(lambda: probe.node.count_publishers("/mppt/r") >= 1, 20,
                     "the tracker's mppt/r")
    probe.spin_for(0.5)
    wall = time.monotonic()
    assert probe.call(SetBool, "/harvester_sim/pause", SetBool.Request(data=False)).success

    tau, after = tracked(probe, diagnostics, lco, optima[7.0])
    simulated = tau / (7.0 * 10.0)              # tau = U* omega_alpha t, omega_alpha = 10
    print(f"\nU* = 7: within 0.1 % of P* = {optima[7.0]['mean_power']:.6e} from tau = "
          f"{tau:.0f} ({simulated:.0f} simulated s, {time.monotonic() - wall:.0f} wall s), "
          f"r = {after[-1][1]:.4f} (r* = {optima[7.0]['r_star']:.4f}), {len(rs)} changes")
    print("r:", " ".join(f"{m.data:.4g}" for _, m in rs))
    assert simulated < 1200.0
    changes_at_7 = len(rs)

    params = probe.parameters("/harvester_sim")
    assert all(res.successful for res in probe.set(params, u_star=7.5))
    tau_75, after = tracked(probe, diagnostics, lco, optima[7.5])
    change = min(float(values(m)["tau"]) for _, m in lco if float(values(m)["u_star"]) == 7.5)
    print(f"U* = 7.5: within 0.1 % of P* = {optima[7.5]['mean_power']:.6e} "
          f"{(tau_75 - change) / 75.0:.0f} simulated s after the change, r = {after[-1][1]:.4f} "
          f"(r* = {optima[7.5]['r_star']:.4f}), {len(rs) - changes_at_7} changes")
    assert powers and all(p.data > 0 for _, p in powers)
    status = tracker_status(diagnostics)
    assert status["target"] == "/harvester_sim" and float(status["r_high"]) == 1000.0

    # the log: the whole r timeline, read by info and compare
    assert tracker.stop() == 0 and sim.stop() == 0
    info = json.loads(_cli("info", log, "--json"))
    initial, *timeline = [e["changes"] for e in info["parameter_timeline"]]
    assert initial["r"] == 0.3 and initial["u_star"] == 7.0
    set_r = [c["r"] for c in timeline if "r" in c]
    assert set_r == [m.data for _, m in rs]
    assert {"u_star": 7.5, "flow_speed": 7.5} in timeline      # U follows (b omega_alpha = 1)
    segments = json.loads(_cli("compare", log, "--json"))["segments"]
    assert [s["r"] for s in segments] == [0.3] + set_r[:changes_at_7] + [set_r[changes_at_7 - 1]] \
        + set_r[changes_at_7:]


def _cli(*args) -> str:
    out = subprocess.run([str(Path(sys.prefix) / "bin" / "harvester-sim"), *map(str, args)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_parameters_descriptors_refusals_and_namespaces(nodes, probe):
    """In a namespace: the tracker finds the harvester and its estimates there; its own
    parameters carry their ranges; bad values are refused with the reason."""
    ns = ["-r", "__ns:=/wing1"]
    nodes({"start_paused": True, "log_path": ""}, extra=ns)
    diagnostics = probe.record(DiagnosticArray, "/diagnostics")
    tracker = nodes({}, executable=MPPT, ready="attached to /wing1/harvester_sim", extra=ns)
    assert "estimates on /wing1/lco" in tracker.output and "in [0.001, 1000]" in tracker.output

    client = probe.parameters("/wing1/harvester_mppt")
    check_descriptors(probe, client, PARAMETERS)

    refused = {"step": 5.0, "min_step": 0.5, "shrink": math.nan, "target": "/other"}
    for name, value in refused.items():
        (res,) = probe.set(client, **{name: value})
        assert not res.successful and res.reason, (name, res)
    (res,) = probe.set(client, min_step=0.5)
    assert "must not exceed step" in res.reason
    (res,) = probe.set(client, step=1)                    # ros2 param set sends an integer
    assert res.successful
    (value,) = probe.wait_future(client.get_parameters(["step"])).values
    assert value.double_value == 1.0

    probe.spin_until(lambda: (s := tracker_status(diagnostics)) and s.get("estimate_topic"),
                     10.0, "the tracker's diagnostics")
    status = tracker_status(diagnostics)
    assert status["target"] == "/wing1/harvester_sim"
    assert status["estimate_topic"] == "/wing1/lco" and status["state"] == "searching"


@pytest.mark.parametrize("args, words", [
    (["-p", "min_step:=0.5"], "must not exceed step"), (["-p", "step:=5.0"], "step"),
    (["-p", "step:=1"], "write doubles"), (["-p", "target:=two words"], "not a valid node name")])
def test_a_bad_configuration_is_one_line_and_exit_2(ros_env, tmp_path, args, words):
    out = subprocess.run([str(MPPT), "--ros-args", *args], env=ros_env, cwd=tmp_path,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and words in out.stderr, out.stderr
    assert out.stderr.count("\n") == 1


def test_a_target_that_is_not_a_harvester_is_an_error(nodes):
    """Pointed at itself (a node without r), it says so and keeps running."""
    tracker = nodes({"target": "harvester_mppt"}, executable=MPPT, ready="is not a harvester")
    assert "cannot use its parameters r and model" in tracker.output


def test_sigterm_stops_it_cleanly_while_waiting_for_a_target(ros_env, tmp_path):
    proc = NodeProcess(ros_env, {}, tmp_path, executable=MPPT)
    proc.wait_for("waiting for the parameter services of /harvester_sim")
    assert proc.stop(signal.SIGTERM) == 0, proc.output
