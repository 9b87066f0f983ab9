"""The real ``sim`` node, its log and ``harvester-sim compare``: the same verdict and the
tab:romfom errors at every sample rate, through U* changes made over ROS, and a stiff
case (r = 0.001) that the node sub-steps instead of diverging.

The node runs as a subprocess (own domain, loopback); a probe in this process watches its
lco estimate and changes its parameters; the log is compared offline afterwards.
"""
from __future__ import annotations

import json

import pytest

from ros_harness import NodeProcess, Probe, latest_status, lco_reached, run_schedule, values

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


def _assert_row(segment: dict) -> None:
    row = _row(segment["u_star"])
    assert segment["status"] == "settled", segment
    for q in QUANTITIES:
        printed = Printed(row["reproject"][q]).value
        assert abs(segment["errors"][q] - printed) <= TOLERANCE, (segment["u_star"], q,
                                                                  segment["errors"][q], printed)


def _run(ros_env, tmp_path, params: dict, schedule):
    path = tmp_path / "runs" / "run.mcap"
    run_schedule(ros_env, tmp_path, params, schedule, path)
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
        start = float(probe.spin_until(lco_reached(lco, 7.3, 0.0), 60, "the first lco")["tau"])
        assert probe.set(client, r=0.001)[0].successful

        def settled_stiff():
            v = values(lco[-1][1])
            return v if (v["settled"] == "true" and v["r"] == "0.001"
                         and float(v["tau"]) > start + 3000) else None
        est = probe.spin_until(settled_stiff, 240, "a settled cycle at r = 0.001")
        probe.spin_for(1.5)
        march = latest_status(diagnostics, "harvester_sim: march")
        assert march.level == DiagnosticStatus.OK, march.message
        assert values(latest_status(diagnostics, "harvester_sim: nfom"))["substeps"] == "4"
    finally:
        if probe is not None:
            probe.close()
        assert node.stop() == 0, node.output
    for key in ("alpha_deg", "v", "period"):
        assert float(est[key]) == pytest.approx(getattr(fine, key), rel=5e-3), key
