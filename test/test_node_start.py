"""The node's parameters at start: overrides by name and type (``-p``, ``--params-file``).

A key addressed to this node that names none of its parameters is a one-line error and
exit status 2 (with the closest name); keys for other nodes and rclpy's own parameters
are accepted; an integer for a double is the double it means, as at run time.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")

SIM = Path(sys.prefix) / "bin" / "sim"


def run_sim(ros_env, tmp_path, *ros_args):
    return subprocess.run([str(SIM), "--ros-args", "-p", "log_path:=''", *ros_args],
                          env=ros_env, cwd=tmp_path, capture_output=True, text=True, timeout=60)


def params_file(tmp_path, text: str) -> str:
    path = tmp_path / "params.yaml"
    path.write_text(text)
    return str(path)


@pytest.fixture
def make_node(ros_env, monkeypatch):
    """make_node(*ros_args) -> an in-process HarvesterNode (paused, no log) or ValueError."""
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    from harvester_sim.ros.node import HarvesterNode
    for key in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR", "AMENT_PREFIX_PATH"):
        monkeypatch.setenv(key, ros_env[key])
    made = []

    def _make(*ros_args):
        ctx = Context()
        rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]),
                   signal_handler_options=SignalHandlerOptions.NO,
                   args=["sim", "--ros-args", "-p", "log_path:=''", "-p", "start_paused:=true",
                         *ros_args])
        made.append((ctx, None))
        node = HarvesterNode(context=ctx)
        made[-1] = (ctx, node)
        return node
    yield _make
    for ctx, node in made:
        if node is not None:
            node.destroy_node()
        rclpy.shutdown(context=ctx)


@pytest.mark.parametrize("args, words", [
    (["-p", "ustar:=7.5"], ["'ustar'", "closest: u_star"]),
    (["-p", "no_such_param:=1.0"], ["'no_such_param'"]),
    (["-p", "u_star:=7.5", "-p", "samplerate:=10.0", "-p", "mountng:=pitch"],
     ["'samplerate' (closest: sample_rate)", "'mountng' (closest: mounting)"]),
])
def test_an_unknown_override_is_a_one_line_error(ros_env, tmp_path, args, words):
    out = run_sim(ros_env, tmp_path, *args)
    assert out.returncode == 2, out
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sim: error: unknown parameter"), out.stderr
    assert all(word in lines[0] for word in words), lines[0]


@pytest.mark.parametrize("section", ["/**", "harvester_sim", "/harvester_sim"])
def test_an_unknown_key_in_a_params_file_is_refused(ros_env, tmp_path, section):
    path = params_file(tmp_path, f"{section}:\n  ros__parameters:\n    u_star: 7.5\n"
                                 "    chi_: 0.3\n")
    out = run_sim(ros_env, tmp_path, "--params-file", path)
    assert out.returncode == 2 and "'chi_' (closest: chi)" in out.stderr, out
    assert "Traceback" not in out.stderr


def test_keys_for_other_nodes_and_rclpy_s_own_parameters_are_accepted(make_node, tmp_path):
    path = params_file(tmp_path, """\
/**:
  ros__parameters:
    u_star: 7.5
    use_sim_time: false
other_node:
  ros__parameters:
    gain: 3.0
/wing2/harvester_sim:
  ros__parameters:
    warp: 9.0
""")
    node = make_node("--params-file", path, "-p", "start_type_description_service:=false")
    assert node.values["u_star"] == 7.5 and node.march.config["u_star"] == 7.5
    assert node.get_parameter("use_sim_time").value is False
    assert not node.has_parameter("gain") and not node.has_parameter("warp")


def test_a_namespaced_node_takes_its_own_section(make_node, tmp_path):
    path = params_file(tmp_path, "/wing1/harvester_sim:\n  ros__parameters:\n    r: 2.0\n"
                                 "/wing2/harvester_sim:\n  ros__parameters:\n    u_str: 9.0\n")
    node = make_node("-r", "__ns:=/wing1", "--params-file", path)
    assert node.values["r"] == 2.0
    with pytest.raises(ValueError, match="'u_str' \\(closest: u_star\\)"):
        make_node("-r", "__ns:=/wing2", "--params-file", path)


def test_an_integer_for_a_double_at_start_is_the_double(make_node, tmp_path):
    from rclpy.parameter import Parameter
    node = make_node("-p", "u_star:=8", "-p", "sample_rate:=100")
    for name, value in (("u_star", 8.0), ("sample_rate", 100.0)):
        p = node.get_parameter(name)
        assert p.type_ == Parameter.Type.DOUBLE and p.value == value and type(p.value) is float
    assert node.march.config["u_star"] == 8.0 and node.sample_rate == 100.0
    # the same from a params file; the descriptor (range, read-only) still applies
    path = params_file(tmp_path, "/**:\n  ros__parameters:\n    chi: 1\n")
    node = make_node("--params-file", path)
    assert node.get_parameter("chi").value == 1.0
    assert node.describe_parameter("chi").floating_point_range[0].to_value == 5.0
    assert node.describe_parameter("model").read_only


@pytest.mark.parametrize("value, words", [("50", "u_star must lie in [1, 20]"),
                                          ("fast", "u_star must be a double"),
                                          ("true", "u_star must be a double")])
def test_a_wrong_value_at_start_is_still_refused(ros_env, tmp_path, value, words):
    out = run_sim(ros_env, tmp_path, "-p", f"u_star:={value}")
    assert out.returncode == 2 and words in out.stderr and "Traceback" not in out.stderr, out
