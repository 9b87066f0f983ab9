"""A failing callback does not kill the node: faults injected into a running node.

The node runs as a subprocess through test/faulty_sim.py (``main`` with trap doors in the
live march, opened by creating files); everything is checked from this process: the
ERROR on /diagnostics, the march stopped, parameters and services still answering,
~/reset recovering, one traceback per distinct fault in the node's log, the fault in the
MCAP log.
"""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

from ros_harness import latest_status, probe, start, values  # noqa: F401 (fixtures)

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

FAULTY_SIM = Path(__file__).with_name("faulty_sim.py")


def test_a_failing_callback_is_a_fault_not_a_crash(start, probe, tmp_path):
    doors = tmp_path / "doors"
    doors.mkdir()
    log_path = tmp_path / "run.mcap"
    diag = probe.record(DiagnosticArray, "/diagnostics")
    node = start({"log_path": str(log_path)},
                 executable=[sys.executable, FAULTY_SIM, doors])
    client = probe.parameters()

    def march():
        status = latest_status(diag, "harvester_sim: march")
        return (status, values(status)) if status is not None else (None, {})

    def level(wanted, after_tau=-1.0):
        status, v = march()
        return status is not None and status.level == wanted and float(v["tau"]) > after_tau

    probe.spin_until(lambda: level(DiagnosticStatus.OK, 10.0), 20, "the march running")

    # a fault in the tick: the march stops, reported once, the node stays up
    (doors / "advance").touch()
    probe.spin_until(lambda: level(DiagnosticStatus.ERROR), 10, "the ERROR")
    status, v = march()
    assert "internal error in the tick: RuntimeError: injected fault in LiveMarch.advance" in (
        status.message), status.message
    assert "~/reset" in status.message and v["internal_errors"] == "1"
    tau_stop = float(v["tau"])
    probe.spin_for(1.5)
    assert march()[1]["tau"] == v["tau"] and node.proc.poll() is None

    # parameters and services still answer
    (result,) = probe.set(client, u_star=7.5)
    assert result.successful, result.reason
    got = probe.wait_future(client.get_parameters(["u_star"]))
    assert got.values[0].double_value == 7.5
    assert probe.call(SetBool, "/harvester_sim/pause", SetBool.Request(data=True)).success
    assert probe.call(SetBool, "/harvester_sim/pause", SetBool.Request(data=False)).success

    # a fault in a service callback: a failed answer, not a crash; the next reset recovers
    (doors / "reset").touch()
    reply = probe.call(Trigger, "/harvester_sim/reset", Trigger.Request())
    assert not reply.success and "internal error in ~/reset" in reply.message, reply.message
    assert probe.call(Trigger, "/harvester_sim/reset", Trigger.Request()).success
    probe.spin_until(lambda: level(DiagnosticStatus.OK, tau_stop + 50.0), 20,
                     "the march to restart after ~/reset")
    assert march()[1]["u_star"] == "7.5"

    # a fault that repeats every tick is counted each time, logged once
    (doors / "lco").touch()
    probe.spin_until(lambda: level(DiagnosticStatus.ERROR), 10, "the second ERROR")
    assert "LiveMarch.lco" in march()[0].message
    probe.spin_until(lambda: int(march()[1]["internal_errors"]) >= 5, 10, "repeated faults")
    (doors / "lco").unlink()
    assert probe.call(Trigger, "/harvester_sim/reset", Trigger.Request()).success
    tau_reset = float(march()[1]["tau"])
    probe.spin_until(lambda: level(DiagnosticStatus.OK, tau_reset + 50.0), 20,
                     "the march to restart again")

    assert node.stop() == 0, node.output
    assert node.output.count("Traceback") == 3, node.output      # advance, reset, lco
    assert node.output.count("in the tick: RuntimeError: injected fault in LiveMarch.lco") == 1

    # the faults are in the run's log too
    from rosbags.highlevel import AnyReader
    errors = set()
    with AnyReader([log_path]) as reader:
        connections = [c for c in reader.connections if c.topic == "/diagnostics"]
        for connection, _, raw in reader.messages(connections=connections):
            for s in reader.deserialize(raw, connection.msgtype).status:
                if s.name == "harvester_sim: march" and s.level == DiagnosticStatus.ERROR[0]:
                    errors.add(s.message.split(";")[0])
    assert errors == {
        "internal error in the tick: RuntimeError: injected fault in LiveMarch.advance",
        "internal error in the tick: RuntimeError: injected fault in LiveMarch.lco"}, errors
