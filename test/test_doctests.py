"""The examples in the docstrings of what a user calls run, and print what they show."""
from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["harvester_sim.model.nfom", "harvester_sim.reduction.nrom",
           "harvester_sim.march.block_march", "harvester_sim.live.march",
           "harvester_sim.live.history", "harvester_sim.live.pacing",
           "harvester_sim.studies.power_map",
           "harvester_sim.studies.optimum_load", "harvester_sim.studies.flutter_table",
           "harvester_sim.studies.gust_response", "harvester_sim.studies.romfom",
           "harvester_sim.logs.reader", "harvester_sim.live.report"]
NEEDS_ROS = {"harvester_sim.logs.reader"}     # its example writes a log of std_msgs


@pytest.mark.parametrize("name", MODULES)
def test_the_examples_run(name):
    if name in NEEDS_ROS:
        pytest.importorskip("std_msgs.msg")
    module = importlib.import_module(name)
    tests = [t for t in doctest.DocTestFinder().find(module) if t.examples]
    assert tests, f"{name} has no example"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for test in tests:
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed"
