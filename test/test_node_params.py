"""The node's parameters, change rules and pacing, without DDS traffic.

The march (``harvester_sim.live.march``), the pacer and the parameter table are ROS-free;
the descriptors and the refusal reasons are checked on an in-process node.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from harvester_sim.live import units
from harvester_sim.live.march import LiveMarch
from harvester_sim.live.pacing import Pacer
from harvester_sim.live.parameters import BY_NAME, PARAMETERS, check, defaults
from harvester_sim.march import initial_state, integrate
from harvester_sim.model import Harvester, nfom
from harvester_sim.model.system import ALPHA, XI, V

ROOT = Path(__file__).resolve().parent.parent


def march(**changes) -> LiveMarch:
    return LiveMarch({**defaults(), **changes})


def test_config_file_holds_the_documented_defaults():
    data = yaml.safe_load((ROOT / "config" / "harvester_sim.yaml").read_text())
    params = data["/**"]["ros__parameters"]
    table = defaults()
    # the SI pair follows u_star and r (live/units.py): a file gives one of each pair
    assert set(params) == set(table) - {"log_path", "flow_speed", "load_resistance"}
    for name, value in params.items():
        assert value == table[name] and type(value) is type(table[name]), name


@pytest.mark.parametrize("name, value, word", [
    ("u_star", math.nan, "finite"), ("u_star", math.inf, "finite"), ("u_star", 0.5, "[1, 20]"),
    ("u_star", "7", "double"), ("u_star", True, "double"), ("r", 0.0, "r must lie"),
    ("chi", -0.1, "chi must lie"), ("mounting", "wing", "plunge, pitch, flap"),
    ("mounting", "none", "plunge, pitch, flap"), ("model", "fom", "nfom, nrom, both"),
    ("treatment", "taylor", "reproject, expand"), ("basis", "critical,bogus", "basis"),
    ("real_time_factor", -1.0, "real_time_factor"), ("sample_rate", 0.0, "sample_rate"),
    ("start_paused", 1, "bool"), ("warp", 1.0, "unknown"),
    ("command_timeout", -0.1, "[0, 3600]"), ("command_timeout", math.inf, "finite"),
    ("max_gust", 1.5, "max_gust"), ("max_flap_moment", math.nan, "finite"),
    ("gust_model", "storm", "none, dryden"), ("gust_intensity", -0.01, "gust_intensity"),
    ("gust_length_scale", 0.0, "gust_length_scale"), ("gust_seed", -1, "gust_seed"),
    ("gust_seed", 2**31, "gust_seed"), ("gust_seed", 1.5, "integer"),
    ("gust_seed", True, "integer")])
def test_invalid_values_are_refused_with_a_reason(name, value, word):
    reason = check(name, value)
    assert reason is not None and word in reason, reason


def test_defaults_are_valid():
    assert all(check(spec.name, defaults()[spec.name]) is None for spec in PARAMETERS)


def test_a_new_u_star_continues_from_the_current_state():
    live = march()
    live.advance(3000)
    x = live.states["nfom"].copy()
    config, systems = live.candidate({"u_star": 7.5})
    live.apply(config, systems)
    np.testing.assert_array_equal(live.states["nfom"], x)
    chunk = live.advance(10)
    harvester = Harvester("plunge", 0.2, 1.0)
    _, expected = integrate(nfom(7.5, harvester=harvester), x, 10, 0.05)
    np.testing.assert_allclose(chunk.full["nfom"], expected, rtol=0, atol=1e-15)


def test_mounting_keeps_the_mechanics_and_discharges_chi_keeps_the_voltage():
    live = march()
    live.advance(4000)
    x = live.states["nfom"].copy()
    assert abs(x[V]) > 1e-3
    live.apply(*live.candidate({"chi": 0.5}))
    np.testing.assert_array_equal(live.states["nfom"], x)
    live.apply(*live.candidate({"mounting": "pitch"}))
    np.testing.assert_array_equal(live.states["nfom"][:V], x[:V])
    assert live.states["nfom"][V] == 0.0
    assert live.systems["nfom"].case.mounting == "pitch"


def test_reduced_state_is_carried_through_the_full_state():
    live = march(model="both")
    live.advance(4000)
    z = live.states["nrom"].copy()
    x_full = live.systems["nrom"].reconstruct(z)
    live.apply(*live.candidate({"u_star": 7.2}))                 # same basis: z unchanged
    np.testing.assert_array_equal(live.states["nrom"], z)
    live.apply(*live.candidate({"mounting": "flap"}))            # new basis
    x_full[V] = 0.0
    expected = live.systems["nrom"].project(x_full)
    np.testing.assert_allclose(live.states["nrom"], expected, atol=1e-15)


def test_staged_changes_are_relative_to_each_other():
    live = march()
    first = live.candidate({"u_star": 7.5})
    second = live.candidate({"u_star": 7.0}, base=first[0])      # back, before either applied
    assert second[1] is not None                                 # so it rebuilds
    live.apply(*first)
    live.apply(*second)
    assert live.systems["nfom"].case.u_star == 7.0


def test_simulated_time_follows_tau_step_by_step():
    live = march(omega_alpha=2.0)
    live.advance(700)
    live.apply(*live.candidate({"u_star": 7.5}))
    live.advance(300)
    assert live.tau == pytest.approx(1000 * 0.05, rel=1e-12)
    assert live.sim_time == pytest.approx(700 * 0.05 / (7 * 2) + 300 * 0.05 / (7.5 * 2), rel=1e-12)


def test_divergence_stops_the_march_and_reset_recovers():
    live = march(divergence_bound=0.02)        # the growing cycle passes 0.02 rad
    chunk = live.advance(20000)
    assert live.fault and "diverged" in live.fault and "exceeds divergence_bound" in live.fault
    assert len(chunk) < 20000 and np.all(np.abs(chunk.full["nfom"]) <= 0.02)
    tau = live.tau
    assert len(live.advance(100)) == 0 and live.tau == tau
    live.apply(*live.candidate({"divergence_bound": 100.0}))
    live.reset()
    assert live.fault is None
    np.testing.assert_array_equal(live.states["nfom"], initial_state(live.systems["nfom"]))
    assert len(live.advance(100)) == 100 and live.tau > tau     # time never goes back


def test_an_unstable_step_is_sub_stepped():
    live = march(r=1e-3, dt=0.5)               # transducer pole -143: Heun needs sub-steps
    chunk = live.advance(2000)
    assert live.fault is None and len(chunk) == 2000
    assert live.substeps["nfom"] == math.ceil(0.5 / (0.9 * 2 / 142.857142857))   # 2/|pole|
    # on the march a fine step gives: the pitch over the last 300 tau of the 1000
    fine = nfom(7.0, harvester=Harvester("plunge", 0.2, 1e-3))
    _, ref = integrate(fine, initial_state(fine), 80000, 0.0125, record_every=40)
    got = np.abs(chunk.full["nfom"][-600:, ALPHA]).max()
    assert got == pytest.approx(np.abs(ref[-600:, ALPHA]).max(), rel=2e-2)


def test_running_estimate_matches_the_measurement():
    live = march()
    live.advance(40000)
    est = live.lco("nfom")
    assert est["settled"]
    assert est["v"] == pytest.approx(0.06696, abs=5e-6)          # doc/model.md section 7
    assert est["alpha_deg"] == pytest.approx(3.0015, abs=5e-5)
    assert live.lco("nfom") is not None
    live.apply(*live.candidate({"u_star": 7.5}))
    assert live.lco("nfom") is None                              # history restarts


@pytest.mark.parametrize("jitter", [0.0, 0.004, 0.013])
def test_pacer_never_drifts(jitter):
    rng = np.random.default_rng(1)
    step = 0.05 / (7 * 10.0)
    pacer = Pacer(2.5, wall_now=100.0, sim_now=0.0)
    wall, sim = 100.0, 0.0
    for _ in range(3000):
        wall += 0.01 + jitter * rng.random()
        sim += pacer.owed_steps(wall, sim, step) * step
        assert 0.0 <= 2.5 * (wall - 100.0) - sim < step * (1 + 1e-6)


def test_pacer_rebase_keeps_time_continuous():
    pacer = Pacer(1.0, 0.0, 0.0)
    pacer.rebase(10.0, 3.0, rate=4.0)                      # e.g. after a pause
    assert pacer.target(10.0) == 3.0 and pacer.target(11.0) == 7.0
    assert Pacer(0.0, 0.0, 0.0).unpaced
    with pytest.raises(ValueError):
        Pacer(0.0, 0.0, 0.0).owed_steps(1.0, 0.0, 1e-3)


@pytest.fixture
def node(ros_env, monkeypatch, tmp_path, request):
    """An in-process HarvesterNode, paused; logging off, or to tmp_path with param "log"."""
    rclpy = pytest.importorskip("rclpy")
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    from harvester_sim.ros.node import HarvesterNode
    for key in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR", "AMENT_PREFIX_PATH"):
        monkeypatch.setenv(key, ros_env[key])
    log_path = str(tmp_path / "run.mcap") if getattr(request, "param", None) == "log" else "''"
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]),
               signal_handler_options=SignalHandlerOptions.NO,
               args=["--ros-args", "-p", f"log_path:={log_path}", "-p", "start_paused:=true"])
    n = HarvesterNode(context=ctx)
    yield n
    n.close()
    n.destroy_node()
    rclpy.shutdown(context=ctx)


def test_descriptors_make_describe_useful(node):
    from rcl_interfaces.msg import ParameterType
    si_ranges = units.ranges(node.values)
    assert si_ranges["flow_speed"] == pytest.approx((1.0, 20.0))     # U* in [1, 20], b w_a = 1
    for spec in PARAMETERS:
        d = node.describe_parameter(spec.name)
        assert d.description and d.read_only == spec.read_only
        if isinstance(spec.default, float):
            assert d.type == ParameterType.PARAMETER_DOUBLE
            assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == (
                si_ranges.get(spec.name, (spec.low, spec.high)))
        if spec.choices:
            assert all(c in d.additional_constraints for c in spec.choices)
    assert {name for name in ("model", "log_path", "start_paused", "marker_rate", "frame_id",
                              "semichord", "air_density", "capacitance", "span", "units")} == {
        s.name for s in PARAMETERS if s.read_only}


def test_node_refuses_and_stays_unchanged(node):
    from rclpy.parameter import Parameter
    cases = {"u_star": (math.nan, "out of range"), "mounting": ("wing", "mounting must be one of"),
             "chi": ("0.3", "Wrong parameter type"), "log_path": ("/tmp/x.mcap", "read-only"),
             "basis": ("nonsense", "basis")}
    for name, (value, reason) in cases.items():
        (result,) = node.set_parameters([Parameter(name, value=value)])
        assert not result.successful and reason in result.reason, (name, result.reason)
    assert node.accepted == 0 and not node._pending
    (result,) = node.set_parameters([Parameter("u_star", value=7.5)])
    assert result.successful and node.march.config["u_star"] == 7.0   # staged, not applied yet
    node._tick()                                                       # between two steps
    assert node.march.config["u_star"] == 7.5 and node.applied == 1
    assert BY_NAME["u_star"].check(7.5) is None
    assert node.march.states["nfom"][ALPHA] == 1e-3 and node.march.states["nfom"][XI] == 0.0


def test_an_integer_for_a_double_is_taken_as_the_double(node):
    # what `ros2 param set /harvester_sim u_star 8` sends
    from rclpy.parameter import Parameter
    (result,) = node.set_parameters([Parameter("u_star", Parameter.Type.INTEGER, 8)])
    assert result.successful, result.reason
    value = node.get_parameter("u_star")
    assert value.type_ == Parameter.Type.DOUBLE and value.value == 8.0
    (result,) = node.set_parameters([Parameter("u_star", Parameter.Type.INTEGER, 50)])
    assert not result.successful and "out of range" in result.reason


@pytest.mark.parametrize("node", ["log"], indirect=True)
def test_a_log_error_shows_on_diagnostics_and_the_march_goes_on(node):
    from diagnostic_msgs.msg import DiagnosticStatus
    assert node.log is not None
    node.log.error = "cannot write log run.mcap: No space left on device"   # as on ENOSPC
    node.paused = False
    node._tick()
    steps = node.march.steps
    time.sleep(0.05)
    node._tick()
    assert node.march.steps > steps
    (log,) = [s for s in node.diagnostic_statuses() if s.name == "harvester_sim: log"]
    assert log.level == DiagnosticStatus.ERROR and "No space left" in log.message


def test_warm_up_loads_the_compiled_kernel_and_changes_nothing():
    """The node warms the kernel before its clock starts: in a new process, the compiled
    march has its kernels loaded after ``warm_up`` alone, and the march is where it was."""
    import subprocess
    import sys
    pytest.importorskip("numba")
    code = ("from harvester_sim.march import kernel; from harvester_sim.live.march import LiveMarch;"
            "from harvester_sim.live.parameters import defaults;"
            "live = LiveMarch({**defaults(), 'model': 'both'}); before = ("
            "kernel.loaded()); live.warm_up();"
            "print(before, kernel.loaded(), live.tau, live.steps)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True).stdout.split()
    # NFOM and NROM, each with and without inputs: the first command does not stall a tick
    assert out == ["0", "4", "0.0", "0"], out
    live = LiveMarch({**defaults(), "model": "both"})
    states = {name: z.copy() for name, z in live.states.items()}
    live.warm_up()
    assert all(np.array_equal(live.states[n], states[n]) for n in states)
