"""The node under load: honest overload figures, services answered promptly at any rate.

The node runs as a subprocess at the defaults of config/harvester_sim.yaml (logging to a
temporary folder, as a user's run logs); a probe in this process measures.
"""
from __future__ import annotations

import pytest

from ros_harness import (Services, burst, latest_status, percentile, probe, round_trips,  # noqa: F401
                         start, values)

pytestmark = [pytest.mark.ros, pytest.mark.serial]
rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

LATENCY_P99 = 0.050     # seconds
REQUESTS = 100
MARCH_KEPT = 0.25
"""Least share of its quiet pace the march keeps while it answers requests as fast as they
come (measured: XXX)."""


def march_status(diag):
    status = latest_status(diag, "harvester_sim: march")
    return (status, values(status)) if status is not None else (None, {})


def at_level(diag, level):
    """A predicate: the values of the newest march status if it is at ``level``."""
    def check():
        status, v = march_status(diag)
        return status is not None and status.level == level and v
    return check


def test_overload_is_counted_and_the_warning_clears(start, probe, tmp_path):
    """real_time_factor 1000 cannot be kept up: every tick (one /clock each) is a missed
    deadline, the achieved factor is reported beside the requested one; back at 1 the
    WARN clears."""
    diag = probe.record(DiagnosticArray, "/diagnostics")
    clock = probe.record(Clock, "/clock")
    start({"log_path": str(tmp_path / "run.mcap")})
    client = probe.parameters()
    probe.spin_until(lambda: march_status(diag)[1].get("missed_deadlines") == "0", 20,
                     "the march running")

    (result,) = probe.set(client, real_time_factor=1000.0)
    assert result.successful

    first = probe.spin_until(at_level(diag, DiagnosticStatus.WARN), 10, "the WARN")
    probe.spin_for(3.0)
    status, last = march_status(diag)
    assert status.level == DiagnosticStatus.WARN and "cannot keep up" in status.message
    assert last["real_time_factor"] == "1000.0"
    achieved = float(last["achieved_real_time_factor"])
    print(f"real_time_factor 1000: achieved {achieved:.3g}, "
          f"{float(last['steps_per_second']):.0f} steps/s")
    assert 1.0 < achieved < 1000.0
    assert f"real_time_factor {achieved:.3g} of 1000" in status.message, status.message
    assert float(last["lag_steps"]) > 1000.0
    ticks = sum(float(first["sim_time"]) < stamp(m) <= float(last["sim_time"]) for _, m in clock)
    missed = int(last["missed_deadlines"]) - int(first["missed_deadlines"])
    assert ticks > 50 and abs(missed - ticks) <= 2, (missed, ticks)

    (result,) = probe.set(client, real_time_factor=1.0)
    assert result.successful

    settled = probe.spin_until(at_level(diag, DiagnosticStatus.OK), 10, "the WARN to clear")
    assert settled["real_time_factor"] == "1.0"
    probe.spin_for(3.0)
    status, v = march_status(diag)
    assert status.level == DiagnosticStatus.OK and status.message == "running"
    assert v["missed_deadlines"] == settled["missed_deadlines"]      # keeping up again
    assert float(v["achieved_real_time_factor"]) == pytest.approx(1.0, rel=0.05)
    assert float(v["lag_steps"]) < 1.0


def stamp(msg) -> float:
    return msg.clock.sec + 1e-9 * msg.clock.nanosec


@pytest.mark.parametrize("rate", [0.0, 1.0], ids=["as-fast-as-possible", "real-time"])
def test_services_answer_within_50_ms_at_any_rate(start, probe, tmp_path, rate):
    diag = probe.record(DiagnosticArray, "/diagnostics")
    start({"real_time_factor": rate, "log_path": str(tmp_path / "run.mcap")})
    services = Services(probe)
    # the march's own pace before any request: the baseline of this run and this machine
    quiet = probe.spin_until(lambda: (v := march_status(diag)[1])
                             and float(v["steps_per_second"]) > 0 and v, 20, "the march under way")
    report = {}
    for name, send in services.send.items():
        seconds = round_trips(probe, send, REQUESTS)
        report[name] = (percentile(seconds, 50), percentile(seconds, 99), max(seconds))
    print(f"round trips at real_time_factor {rate:g} (median, p99, max, ms): " + "; ".join(
        f"{k} {a * 1e3:.1f}, {b * 1e3:.1f}, {c * 1e3:.1f}" for k, (a, b, c) in report.items()))
    for name, (_, p99, _) in report.items():
        assert p99 < LATENCY_P99, (name, report)
    # a burst of requests is queued and answered, none dropped
    for name, send in services.send.items():
        assert burst(probe, send, REQUESTS) == REQUESTS, name
    status, v = march_status(diag)
    assert status.level != DiagnosticStatus.ERROR, status.message
    if rate == 0.0:        # the march went on between the requests, near its quiet pace
        ratio = float(v["steps_per_second"]) / float(quiet["steps_per_second"])
        print(f"steps per second after the requests / before: {ratio:.2f}")
        assert ratio > MARCH_KEPT
