"""The live march's running limit-cycle estimate is evaluated once per completed cycle
(``LiveMarch.lco``), ROS-free: counts in simulated time, and the estimate against the
rule evaluated afresh on the same history."""
from __future__ import annotations

import numpy as np
import pytest

from harvester_sim.live.history import SETTLE_SAMPLES
from harvester_sim.live.march import LiveMarch
from harvester_sim.live.parameters import defaults
from harvester_sim.model.system import V


def _march(config: dict, tau: float, piece: int):
    """March ``tau`` in pieces of ``piece`` steps, asking for the estimate after each piece
    (as the node's reports do); returns the march, the evaluations made and the upward
    voltage crossings of the remembered history counted independently."""
    live = LiveMarch(config)
    evaluations = []
    evaluate = live._evaluate
    live._evaluate = lambda name: evaluations.append(live.tau) or evaluate(name)
    while live.tau < tau:
        live.advance(piece)
        live.lco("nfom")
    v = live._history.full("nfom")[:, V]
    crossings = int(np.sum((v[:-1] < 0) & (v[1:] >= 0)))
    return live, evaluations, crossings


@pytest.mark.parametrize("piece", [28, 7, 500])
def test_one_evaluation_per_completed_cycle(piece):
    live, evaluations, _ = _march(defaults(), 3000.0, piece)
    estimate = live.lco("nfom")
    assert estimate["status"] == "settled"
    period = estimate["period"]
    settled = [t for t in evaluations if t > 1500.0]   # after the first cycles' evaluations
    # one evaluation per cycle (each once SETTLE_SAMPLES states follow its crossing)
    assert abs(len(settled) - 1500.0 / period) <= 2, (len(settled), 1500.0 / period)
    gaps = np.diff(settled)
    assert np.all(np.abs(gaps - period) < 0.05 * period + piece * 0.05), gaps


def test_the_estimate_is_the_rule_on_the_history_once_its_cycle_is_complete():
    live, _, _ = _march(defaults(), 2500.0, 28)
    # march on until the newest crossing has just SETTLE_SAMPLES states after it
    while live._history.after != SETTLE_SAMPLES:
        live.advance(1)
    estimate, fresh = live.lco("nfom"), live._evaluate("nfom")
    assert estimate.keys() == fresh.keys()
    for key, value in fresh.items():
        assert estimate[key] == value, key


def test_before_its_first_whole_cycle_the_estimate_is_evaluated_at_every_call():
    live, evaluations, crossings = _march(defaults(), 60.0, 28)    # < one period (74 tau)
    assert live.lco("nfom") is None and crossings <= 1
    assert len(evaluations) == int(np.ceil(60.0 / (28 * 0.05))) + 1
