"""Limit cycles by the paper's block march against the paper (tab:romfom column 2, the
U* = 7 checks of Section 5.4), and the `harvester-sim lco` contract."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from _cli import in_process
from harvester_sim.march import find_lco, find_lcos
from harvester_sim.march.block_march import LCO_KEYS
from harvester_sim.model import Harvester, nfom
from harvester_sim.paper_values import Printed, load, printed

CASE = Harvester("plunge", 0.2, 1.0)


@pytest.fixture(scope="module")
def romfom():
    """The NFOM at every U* of tab:romfom, in one batched march."""
    rows = load()["tab:romfom"]["rows"]
    us = [float(row["u_star"]) for row in rows]
    results = find_lcos([nfom(u, harvester=CASE) for u in us], keep_history=True)
    return rows, dict(zip(us, results))


def test_romfom_column_two(romfom):
    rows, results = romfom
    for row in rows:
        res = results[float(row["u_star"])]
        if "alpha_nfom_deg" in row:
            assert res.status == "converged", row["u_star"]
            assert res.blocks == 3  # doc/model.md section 7: every speed converges in 3 blocks
            assert Printed(row["alpha_nfom_deg"]).agrees(res.alpha_deg), (row, res.alpha_deg)
        else:  # 6.20 and 6.30: below the Hopf point the NFOM decays
            assert res.status == "decayed", row["u_star"]
            assert res.alpha_deg is None and res.mean_power_ref is None
            assert res.growth_rate < 0


def test_checks_at_the_construction_point(romfom):
    _, results = romfom
    res = results[7.0]
    assert printed("text", "nfom_pitch_amplitude_uref_deg").agrees(res.alpha_deg)
    assert printed("text", "nfom_flap_amplitude_uref_deg").agrees(res.delta_deg)
    assert printed("text", "lco_omega0").agrees(res.omega)
    assert printed("text", "nfom_voltage_plunge_ratio").agrees(res.v / res.xi)
    assert printed("text", "voltage_crest_factor").agrees(res.crest_factor)
    assert printed("text", "nfom_flap_amplitude_u640_deg").agrees(results[6.4].delta_deg)
    assert printed("text", "nfom_flap_amplitude_u800_deg").agrees(results[8.0].delta_deg)
    # growth rate is the linear one of A (tab:linear, FOM column)
    assert printed("tab:linear", "rows", 5, "fom").agrees(res.growth_rate)
    # the period and the power, measured independently on the recorded last block
    t, x = res.history["t"], res.history["x"]
    assert t.shape == (20000,) and x.shape == (20000, 15)
    assert t[-1] == pytest.approx(3 * 1000.0)
    # the period from the pitch crossings (the code measures it on the voltage); linear
    # interpolation of the crossings at 1500 samples per cycle: measured 1.3e-9 apart
    a = x[:, 1]
    i = np.flatnonzero((a[:-1] < 0) & (a[1:] >= 0))
    up = t[i] - a[i] * (t[i + 1] - t[i]) / (a[i + 1] - a[i])
    assert (up[-1] - up[0]) / (up.size - 1) == pytest.approx(res.period, rel=1e-7)
    # Eq. (power) as the paper writes it, a time average over whole cycles of the voltage
    # (between its first and last upward crossing, where v = 0) ...
    v, xi_rate = x[:, 14], x[:, 3]
    j = np.flatnonzero((v[:-1] < 0) & (v[1:] >= 0))
    c0, c1 = (t[j] - v[j] * (t[j + 1] - t[j]) / (v[j + 1] - v[j]))[[0, -1]]
    w = (t > c0) & (t < c1)
    tw = np.concatenate([[c0], t[w], [c1]])
    vw = np.concatenate([[0.0], v[w], [0.0]])
    rate = np.concatenate([[np.interp(c0, t, xi_rate)], xi_rate[w], [np.interp(c1, t, xi_rate)]])
    power = CASE.chi * np.trapezoid(vw ** 2, tw) / CASE.r / (c1 - c0)
    # ... equals the code's sample mean up to the sampling of the window, O(dt / T) = 5e-5
    # (measured 2.6e-5), and the energy balance of Eq. (circuit) over whole cycles,
    # <v^2>/(U* r) = <v xi'>, i.e. the load takes what the transducer takes from the
    # motion: chi U* <v xi'> (measured 4.8e-9 apart, both trapezoidal on the same samples)
    assert res.mean_power == pytest.approx(power, rel=1e-4)
    balance = CASE.chi * 7.0 * np.trapezoid(vw * rate, tw) / (c1 - c0)
    assert balance == pytest.approx(power, rel=1e-7)
    # (mean_power_ref, the common reference, is checked against the paper by the
    # power-map optima in test_power_map.py)


def test_thresholds_are_parameters():
    system = nfom(7.0, harvester=CASE)
    capped = find_lco(system, max_blocks=2)
    assert capped.status == "unconverged" and capped.blocks == 2
    assert capped.alpha_deg is not None  # measured on the last block all the same
    loose = find_lco(system, tol=0.5, block_steps=4000)
    assert loose.status == "converged" and loose.blocks < 20
    # an amplitude floor above the start amplitude decays at once
    assert find_lco(system, floor=1.0).status == "decayed"
    # another start state: from a large pitch the cycle is approached from above
    x0 = np.zeros(15)
    x0[1] = 0.1
    from_above = find_lco(system, x0=x0)
    assert from_above.status == "converged"
    assert from_above.alpha_deg == pytest.approx(3.0015, abs=2e-3)
    for bad in ({"dt": -1}, {"block_steps": 1}, {"max_blocks": 1.5}, {"tol": 0}, {"floor": -1}):
        with pytest.raises(ValueError):
            find_lco(system, **bad)
    with pytest.raises(ValueError, match="x0"):
        find_lco(system, x0=np.zeros(14))


_cli = in_process


def test_cli_lco_json_contract(capsys):
    code, out, _ = _cli(capsys, "lco", "--u-star", "7", "--mounting", "plunge", "--chi", "0.2",
                        "--r", "1", "--json")
    assert code == 0
    payload = json.loads(out)
    assert set(LCO_KEYS) <= set(payload)
    assert payload["status"] == "converged" and payload["blocks"] == 3
    assert Printed("3.00").agrees(payload["alpha_deg"])
    code, out, _ = _cli(capsys, "lco", "--u-star", "6.2", "6.4", "--json")
    cases = json.loads(out)["cases"]
    assert [c["status"] for c in cases] == ["decayed", "converged"]
    assert cases[0]["alpha_deg"] is None and set(LCO_KEYS) <= set(cases[0])


@pytest.mark.parametrize("argv, message", [
    (["--chi", "-1"], "chi"), (["--u-star", "0"], "--u-star"), (["--mounting", "wing"], "mounting"),
    (["--compare"], "--compare has no effect without --model nrom"), (["--max-blocks", "1"], "max_blocks"),
])
def test_cli_lco_bad_input(capsys, argv, message):
    code, out, err = _cli(capsys, "lco", *argv)
    assert code == 2 and out == ""
    assert message in err and len(err.strip().splitlines()) == 1


def test_cli_lco_compare_nrom(capsys):
    code, out, _ = _cli(capsys, "lco", "--u-star", "7.5", "--model", "nrom", "--compare", "--json")
    assert code == 0
    errors = json.loads(out)["errors"]
    row = next(r for r in load()["tab:romfom"]["rows"] if r["u_star"] == "7.50")
    for key in ("alpha", "xi", "delta", "v", "mean_power"):
        assert Printed(row["reproject"][key]).agrees(errors[key]), key
    assert errors["period"] < 0  # the NROM period is short (Section 5.4)


def test_cli_lco_shooting_wired():
    # --method shooting goes through harvester_sim.orbits.lco_shooting: same keys plus stability
    out = subprocess.run([sys.executable, "-m", "harvester_sim.cli.main", "lco", "--u-star", "7",
                          "--method", "shooting", "--json"], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    payload = json.loads(out.stdout)
    assert set(LCO_KEYS) - {"blocks"} <= set(payload)
    assert Printed("3.00").agrees(payload["alpha_deg"])
    assert payload["stable"] is True and len(payload["multipliers"]) == 15
