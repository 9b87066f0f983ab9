"""harvester_sim.model.si_keys: the SI keys beside a result's dimensionless keys, as the
node's lco estimate and the offline tools carry them."""
from __future__ import annotations

import math

import pytest

from harvester_sim.model.si_keys import add_si
from harvester_sim.model.wing import Wing, to_si

WING = Wing(semichord=0.1, air_density=1.225, capacitance=1e-7, omega_alpha=25.0, span=0.5)


def test_an_lco_estimate_gains_its_si_keys_and_keeps_its_own():
    estimate = {"alpha_deg": 3.0, "xi": 0.1318, "delta_deg": 0.37, "v": 0.06696,
                "period": 74.315, "omega": 0.084548, "mean_power": 4.4974e-4,
                "mean_power_ref": 1.799e-5, "u_star": 7.0, "chi": 0.2, "r": 1.0,
                "mounting": "plunge", "tau": 1000.0}
    out = add_si(WING, estimate)
    assert {k: out[k] for k in estimate} == estimate
    assert out["plunge_m"] == pytest.approx(0.01318)
    assert out["voltage_v"] == pytest.approx(float(to_si(WING, "voltage", 0.06696)))
    assert out["period_s"] == pytest.approx(74.315 / 175.0)
    assert out["frequency_hz"] == pytest.approx(0.084548 * 175.0 / (2 * math.pi))
    assert out["mean_power_w"] == pytest.approx(float(to_si(WING, "power", 4.4974e-4)))
    assert out["flow_speed_m_s"] == 17.5 and out["load_resistance_ohm"] == pytest.approx(4e5)


def test_nesting_missing_values_and_opaque_tables():
    result = {"u_star": 7.0, "mounting": "pitch", "cells": [{"chi": 0.5, "r": 2.0, "v": None,
                                                             "mean_power": float("nan")}],
              "errors": {"v": 1.5}, "summary": {"xi": {"amplitude": 0.2, "phase_deg": 10.0}}}
    out = add_si(WING, result)
    cell = out["cells"][0]
    assert cell["load_resistance_ohm"] == pytest.approx(8e5)
    assert "voltage_v" not in cell and "mean_power_w" not in cell      # None and NaN stay out
    assert out["errors"] == {"v": 1.5}                                   # per cent, not volts
    assert out["summary"]["plunge_m"] == {"amplitude": pytest.approx(0.02)}
    assert "voltage_v" not in add_si(WING, {"v": 0.1, "chi": 0.2})       # no mounting: no volts
