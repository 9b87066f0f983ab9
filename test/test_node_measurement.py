"""The real ``sim`` node, its log and ``harvester-sim compare``: the same verdict and the
tab:romfom errors at every sample rate, through U* changes made over ROS, and a stiff
case (r = 0.001) that the node sub-steps instead of diverging.

The node runs as a subprocess (own domain, loopback); a probe in this process watches its
lco estimate and changes its parameters; the log is compared offline afterwards.
"""
from __future__ import annotations

import json

import pytest

from ros_harness import NodeProcess, Probe, latest_status, values

pytestmark = [pytest.mark.ros, pytest.mark.slow]
pytest.importorskip("rclpy")
pytest.importorskip("mcap")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402

from harvester_sim.cli.main import main  # noqa: E402
from harvester_sim.paper_values import Printed, load  # noqa: E402

QUANTITIES = ("alpha", "xi", "delta", "v", "mean_power")
TOLERANCE = 0.05            # percentage points against the printed tab:romfom errors


def _row(u_star: float) -> dict:
    return {Printed(r["u_star"]).value: r for r in load()["tab:romfom"]["rows"]}[u_star]


def _compare(path, capsys) -> list[dict]:
    code = main(["compare", str(path), "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)["segments"]


def _reached(lco: list, u_star: float, tau: float):
    """The newest lco estimate of U* = u_star at tau >= ``tau``, else None."""
    def check():
        if lco:
            v = values(lco[-1][1])
            if float(v["u_star"]) == u_star and float(v["tau"]) >= tau:
                return v
        return None
    return check


def _assert_row(segment: dict) -> None:
    row = _row(segment["u_star"])
    assert segment["status"] == "settled", segment
    for q in QUANTITIES:
        printed = Printed(row["reproject"][q]).value
        assert abs(segment["errors"][q] - printed) <= TOLERANCE, (segment["u_star"], q,
                                                                  segment["errors"][q], printed)


def _run(ros_env, tmp_path, params: dict, schedule, probe_timeout: float = 240.0):
    """Start the node, follow ``schedule`` [(u_star, tau_span)] (each U* after the first
    set over ROS once the previous one ran tau_span), stop it; the log path."""
    path = tmp_path / "runs" / "run.mcap"
    node = NodeProcess(ros_env, {**params, "log_path": str(path)}, tmp_path)
    probe = None
    try:
        node.wait_started()
        probe = Probe(ros_env)
        lco = probe.record(DiagnosticStatus, "/nfom/lco")
        client = probe.parameters()
        for k, (u_star, tau_span) in enumerate(schedule):
            if k:
                assert probe.set(client, u_star=u_star)[0].successful
            start = float(probe.spin_until(_reached(lco, u_star, 0.0), probe_timeout,
                                           f"U* = {u_star}")["tau"])
            probe.spin_until(_reached(lco, u_star, start + tau_span), probe_timeout,
                             f"{tau_span} tau at U* = {u_star}")
    finally:
        if probe is not None:
            probe.close()
        assert node.stop() == 0, node.output
    return path


@pytest.mark.parametrize("rate", [20.0, 37.0, 50.0, 200.0, 1000.0])
def test_compare_gives_one_settled_segment_at_every_sample_rate(ros_env, tmp_path, capsys,
                                                                rate):
    """model both at U* = 7.5 (reproject), as fast as possible, from rest."""
    path = _run(ros_env, tmp_path, {"model": "both", "u_star": 7.5, "treatment": "reproject",
                                    "real_time_factor": 0.0, "sample_rate": rate},
                [(7.5, 4000.0)])
    (segment,) = _compare(path, capsys)
    assert segment["u_star"] == 7.5
    _assert_row(segment)


def test_changes_over_ros_at_the_default_sample_rate(ros_env, tmp_path, capsys):
    """U* = 6.8 -> 7.0 -> 7.5 -> 8.0 set over ROS while the node runs as fast as possible,
    sampling at its default 50 per simulated second."""
    path = _run(ros_env, tmp_path, {"model": "both", "u_star": 6.8, "treatment": "reproject",
                                    "real_time_factor": 0.0},
                [(6.8, 4000.0), (7.0, 3000.0), (7.5, 3000.0), (8.0, 3000.0)])
    segments = _compare(path, capsys)
    assert [s["u_star"] for s in segments] == [6.8, 7.0, 7.5, 8.0]
    for segment in segments:
        _assert_row(segment)


def test_a_stiff_load_is_sub_stepped_by_the_node(ros_env, tmp_path):
    """r = 0.001 at U* = 7.3 (transducer pole -137, outside Heun's region at dtau = 0.05)
    set over ROS: no fault, and the node's cycle is the one a fine step gives offline."""
    from harvester_sim.march import find_lco
    from harvester_sim.model import Harvester, nfom

    fine = find_lco(nfom(7.3, harvester=Harvester("plunge", 0.2, 1e-3)), dt=0.0025,
                    block_steps=400000)
    node = NodeProcess(ros_env, {"u_star": 7.3, "real_time_factor": 0.0, "log_path": ""},
                       tmp_path)
    probe = None
    try:
        node.wait_started()
        probe = Probe(ros_env)
        lco = probe.record(DiagnosticStatus, "/lco")
        diagnostics = probe.record(DiagnosticArray, "/diagnostics")
        client = probe.parameters()
        start = float(probe.spin_until(_reached(lco, 7.3, 0.0), 60, "the first lco")["tau"])
        assert probe.set(client, r=0.001)[0].successful
        est = probe.spin_until(
            lambda: (lambda v: v if v and v.get("settled") == "true" and v["r"] == "0.001"
                     and float(v["tau"]) > start + 3000 else None)(
                values(lco[-1][1]) if lco else None), 240, "a settled cycle at r = 0.001")
        probe.spin_for(1.5)
        march = latest_status(diagnostics, "harvester_sim: march")
        assert march.level == DiagnosticStatus.OK, march.message
    finally:
        if probe is not None:
            probe.close()
        assert node.stop() == 0, node.output
    for key in ("alpha_deg", "v", "period"):
        assert float(est[key]) == pytest.approx(getattr(fine, key), rel=5e-3), key
