"""The node's /diagnostics report (harvester_sim.live.report), without ROS."""
from __future__ import annotations

import math
import time
from types import SimpleNamespace

import pytest

from harvester_sim.live.commands import Command
from harvester_sim.live.march import LiveMarch
from harvester_sim.live.pacing import Pacer
from harvester_sim.live.parameters import defaults
from harvester_sim.live.report import Report, inputs_status, log_status


@pytest.fixture(scope="module")
def march():
    return LiveMarch(defaults())


def node_of(march, **kwargs):
    values = defaults()
    fields = dict(march=march, values=values, rtf=1.0, paused=False, missed=0, ticks=3,
                  lag_steps=0.0, max_lag_steps=0.0, accepted=0, applied=0, internal_errors=0,
                  last_missed=-math.inf, pacer=Pacer(1.0, 0.0, 0.0), log=None,
                  commands={"gust": Command("gust", 0.1, 1.0)})
    fields.update(kwargs)
    return SimpleNamespace(**fields)


def test_the_achieved_rates_are_those_between_the_ends_of_two_marches(march):
    report = Report(now=10.0, sim_time=1.0, steps=100)
    report.marched(now=10.1, sim_time=1.2, steps=200)     # too short a window: kept at 0
    (status, *_) = report.statuses(node_of(march))
    assert (status.values["achieved_real_time_factor"], status.values["steps_per_second"]) == (0, 0)
    report.marched(now=10.5, sim_time=2.0, steps=600)
    (status, *_) = report.statuses(node_of(march))
    assert status.values["achieved_real_time_factor"] == pytest.approx(2.0)
    assert status.values["steps_per_second"] == pytest.approx(1000.0)
    report.rebase(now=20.0, sim_time=2.0, steps=600)      # paused: the rates drop to 0
    (status, *_) = report.statuses(node_of(march, paused=True))
    assert status.text == "paused" and status.values["achieved_real_time_factor"] == 0.0


def test_the_march_warns_while_deadlines_were_missed_recently_and_errors_on_a_fault(march):
    report = Report(now=0.0, sim_time=0.0, steps=0)
    behind = report.statuses(node_of(march, missed=4, last_missed=time.monotonic()))[0]
    assert behind.level == "warn" and "4 missed deadlines" in behind.text
    recovered = report.statuses(node_of(march, missed=4, last_missed=time.monotonic() - 3))[0]
    assert recovered.level == "ok" and recovered.values["missed_deadlines"] == 4
    march.fault = "diverged"
    try:
        statuses = report.statuses(node_of(march))
    finally:
        march.fault = None
    assert [s.level for s in statuses[:2]] == ["error", "error"]
    assert [s.name for s in statuses] == ["harvester_sim: march", "harvester_sim: nfom",
                                          "harvester_sim: inputs", "harvester_sim: log"]


def test_a_silent_input_warns_and_turbulence_is_named():
    gust = Command("gust", 0.1, 1.0)
    gust.receive(0.05, now=0.0)
    values = {**defaults(), "gust_model": "dryden", "gust_seed": 7}
    assert inputs_status([gust], values).level == "ok"
    assert gust.expire(now=5.0)
    status = inputs_status([gust], values)
    assert status.level == "warn" and "gust silent for more than command_timeout" in status.text
    assert "dryden turbulence" in status.text and "seed 7" in status.text
    assert log_status(None) == ("harvester_sim: log", "ok", "disabled", {})
    failed = log_status(SimpleNamespace(error="disk full", path="/x.mcap"))
    assert failed.level == "error" and failed.text == "disk full"
