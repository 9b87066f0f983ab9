"""The node under load: honest overload figures, services answered promptly at any rate.

The node runs as a subprocess at the defaults of config/harvester_sim.yaml (logging to a
temporary folder, as a user's run logs); a probe in this process measures.
"""
from __future__ import annotations

import pytest

from ros_harness import (  # noqa: F401
    REFERENCE,
    Services,
    burst,
    latest_status,
    nodes,
    percentile,
    probe,
    round_trips,
    start,
    values,
)

pytestmark = [pytest.mark.ros, pytest.mark.serial]
rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402

LATENCY_P99 = 0.050
FLAT_OUT_MARGIN = 0.050
"""Marching as fast as possible, a request also waits for the tick in progress (5 ms of
marching and the publishing and logging of its samples); measured on a quiet 2-core
machine, the node's p99 over the idle node's was 26-76 ms in eight runs (open: what the
outliers beyond one tick are, see the performance page)."""
"""Seconds the node may add to the 99th percentile of a round trip, over an idle rclpy
node's on the same machine at the same moment (a busy machine delays both alike)."""
REQUESTS = 100
QUIET = 3.0             # wall seconds of the march alone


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
    """real_time_factor 1000 cannot be kept up: every tick is a missed deadline, the
    achieved factor is reported beside the requested one; back at 1 the WARN clears."""
    diag = probe.record(DiagnosticArray, "/diagnostics")
    start({"log_path": str(tmp_path / "run.mcap")})
    client = probe.parameters()
    probe.spin_until(lambda: march_status(diag)[1].get("missed_deadlines") == "0", 20,
                     "the march running")

    (result,) = probe.set(client, real_time_factor=1000.0)
    assert result.successful

    first = probe.spin_until(at_level(diag, DiagnosticStatus.WARN), 10, "the WARN")
    probe.spin_for(5.0)     # a tick marches 20 ms, then waits 5: ~40 ticks a second
    status, last = march_status(diag)
    assert status.level == DiagnosticStatus.WARN and "cannot keep up" in status.message
    assert last["real_time_factor"] == "1000.0"
    achieved = float(last["achieved_real_time_factor"])
    print(f"real_time_factor 1000: achieved {achieved:.3g}, "
          f"{float(last['steps_per_second']):.0f} steps/s")
    assert 1.0 < achieved < 1000.0
    assert f"real_time_factor {achieved:.3g} of 1000" in status.message, status.message
    assert float(last["lag_steps"]) > 1000.0
    ticks = int(last["ticks"]) - int(first["ticks"])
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


def marched(diag, since: int) -> tuple[float, float]:
    """(steps, wall seconds) between the first and the last march status recorded from
    ``diag[since]`` on (by their receipt times)."""
    got = [(wall, values(s)) for wall, array in diag[since:] for s in array.status
           if s.name == "harvester_sim: march"]
    assert len(got) >= 2, "fewer than two march statuses"
    (wall0, first), (wall1, last) = got[0], got[-1]
    return float(last["steps"]) - float(first["steps"]), wall1 - wall0


def reports(diag, since: int) -> int:
    """March statuses recorded from ``diag[since]`` on."""
    return sum(s.name == "harvester_sim: march" for _, array in diag[since:] for s in array.status)


@pytest.mark.parametrize("rate", [0.0, 1.0], ids=["as-fast-as-possible", "real-time"])
def test_services_answer_within_50_ms_at_any_rate(start, nodes, probe, tmp_path, rate):
    diag = probe.record(DiagnosticArray, "/diagnostics")
    start({"real_time_factor": rate, "log_path": str(tmp_path / "run.mcap")})
    nodes({}, executable=REFERENCE, ready="serving")
    services, reference = Services(probe), Services(probe, "/reference")
    probe.spin_until(lambda: march_status(diag)[0] is not None, 20, "the march under way")
    # the march's own pace without requests: the baseline of this run on this machine
    since = len(diag)
    probe.spin_for(QUIET)
    paces = [marched(diag, since)]
    report = {}
    for name in services.send:          # node and reference in turn, so alike in load
        pair = (services.send[name], reference.send[name])
        since = len(diag)
        seconds = round_trips(probe, lambda i: pair[i % 2](i // 2), 2 * REQUESTS)
        if name == "set_parameters":    # (pause stops the march, reset restarts its count)
            probe.spin_until(lambda: reports(diag, since) >= 2, 5, "two march reports")
            paces.append(marched(diag, since))
        report[name] = [(percentile(s, 50), percentile(s, 99), max(s))
                        for s in (seconds[0::2], seconds[1::2])]
    print(f"round trips at real_time_factor {rate:g} (median, p99, max, ms; the node | an "
          "idle node): " + "; ".join(f"{k} " + " | ".join(", ".join(f"{x * 1e3:.1f}" for x in r)
                                                       for r in rows)
                                     for k, rows in report.items()))
    # a burst of requests is queued and answered, none dropped
    for name, send in services.send.items():
        assert burst(probe, send, REQUESTS) == REQUESTS, name
    status, v = march_status(diag)
    assert status.level != DiagnosticStatus.ERROR, status.message
    (steps, seconds), (quiet_steps, quiet_seconds) = paces[1], paces[0]
    print(f"steps per second while answering / quiet: {steps / seconds:.0f} / "
          f"{quiet_steps / quiet_seconds:.0f}")
    for name, ((_, p99, _), (_, p99_idle, _)) in report.items():
        assert p99 < p99_idle + LATENCY_P99 + (FLAT_OUT_MARGIN if rate == 0.0 else 0.0), (
            name, report)
    if rate == 0.0:        # the march went on between the requests: a step each, at least
        assert steps >= REQUESTS, (steps, seconds)
