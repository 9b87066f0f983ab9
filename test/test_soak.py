"""The node's soak, inside make test: a little over three minutes, two of them at the
exact defaults of config/harvester_sim.yaml at real time (test/soak.py; its long version
is ``make soak``)."""
from __future__ import annotations

import pytest

import soak

# a group of its own (test/conftest.py), beside the serial one: its node takes about 15 % of
# a core, so the three minutes of waiting hold up no other test
pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.xdist_group("soak")]
pytest.importorskip("rclpy")


def test_soak(ros_env, tmp_path):
    report = soak.run(ros_env, soak.SHORT, tmp_path)
    summary = soak.text(report)
    print(summary)
    assert soak.failures(report) == [], summary + "\n" + report["node_output_tail"]
