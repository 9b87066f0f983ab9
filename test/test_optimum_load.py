"""The optimum load r* against independent answers: a fine grid of the paper's block march,
the paper's power-map optimum (Section 5.3) and the impedance-matching limit of weak
coupling; the `harvester-sim optimum-load` contract."""
from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from harvester_sim.cli.main import main
from harvester_sim.march import find_lcos
from harvester_sim.model import Harvester, nfom
from harvester_sim.paper_values import printed
from harvester_sim.studies.optimum_load import optimum_load
from harvester_sim.studies.power_map import DEFAULT_RS

KEYS = {"u_star", "mounting", "chi", "model", "r_star", "at_bound", "mean_power",
        "mean_power_ref", "alpha_deg", "v", "period", "omega", "flatness", "band", "curve",
        "unimodal", "evaluations", "method"}


@pytest.fixture(scope="module")
def plunge():
    """The acceptance case of the tracker: plunge, chi = 1.0, U* = 7."""
    return optimum_load(7.0, "plunge", 1.0)


def marched_powers(rs, chi=1.0, u_star=7.0):
    """Mean power of the paper's block march (Heun, dtau = 0.05) at each r."""
    results = find_lcos([nfom(u_star, harvester=Harvester("plunge", chi, r)) for r in rs],
                        tol=1e-6)
    assert all(res.status == "converged" for res in results)
    return np.array([res.mean_power for res in results])


def test_maximum_agrees_with_a_fine_grid_of_the_paper_march(plunge):
    rs = 10.0 ** (np.arange(18, 40) / 100)          # 1.51 .. 2.45, 2.3 % apart
    p = marched_powers(rs)
    k = int(np.argmax(p))
    assert 0 < k < rs.size - 1
    spacing = math.log(rs[1] / rs[0])
    assert abs(math.log(rs[k] / plunge["r_star"])) <= 0.5 * spacing
    # vertex of the parabola (in ln r) through the best node and its neighbours
    x = np.log(rs[k - 1:k + 2])
    a, b, c = np.polyfit(x, p[k - 1:k + 2], 2)
    vertex = -b / (2 * a)
    assert abs(math.exp(vertex) / plunge["r_star"] - 1.0) < 3e-3
    # the march's mean power differs from the orbit's by Heun's O(dtau^2) error (~1e-5)
    # and the sample mean over a window of whole cycles (a few 1e-5)
    peak = np.polyval([a, b, c], vertex)
    assert abs(peak / plunge["mean_power"] - 1.0) < 1e-4
    assert p.max() <= plunge["mean_power"] * (1.0 + 1e-4)
    # and the curve the optimiser reports is the march's curve
    curve = plunge["curve"]
    marched = marched_powers([row["r"] for row in curve])
    assert np.allclose(marched, [row["mean_power"] for row in curve], rtol=1e-4, atol=0.0)


def test_the_paper_power_map_optimum_is_the_grid_node_next_to_r_star(plunge):
    """The paper's 9.35e-5 at r = 1.78 is the best node of r = 10^(k/4): the continuous
    optimum lies between that node's neighbours and is slightly higher."""
    rs = np.array(DEFAULT_RS)
    p_ref = marched_powers(rs) * plunge["mean_power_ref"] / plunge["mean_power"]
    k = int(np.argmax(p_ref))
    assert printed("text", "power_map_plunge_max_r").agrees(rs[k])
    assert printed("text", "power_map_plunge_max").agrees(p_ref[k])
    assert printed("text", "power_map_plunge_max_chi").agrees(plunge["chi"])
    assert rs[k - 1] < plunge["r_star"] < rs[k + 1]
    assert plunge["mean_power_ref"] > p_ref[k]
    assert not printed("text", "power_map_plunge_max").agrees(plunge["mean_power_ref"])


def test_weak_coupling_is_impedance_matching():
    """chi -> 0: the motion does not feel the load; for a prescribed motion of frequency
    omega (per unit tau), v' = q' - v / (U* r) gives <v^2> / r proportional to
    r / (1 + (U* omega r)^2), so r* = 1 / (U* omega) and P(rho r*) / P* = 2 rho / (1 + rho^2)."""
    u = 7.0
    res = optimum_load(u, "plunge", 1e-3, points=5)
    matched = 1.0 / (u * res["omega"])
    assert res["r_star"] == pytest.approx(matched, rel=1e-3)
    for f in res["flatness"]:
        rho = f["factor"]
        assert f["relative"] == pytest.approx(2 * rho / (1 + rho * rho) - 1, abs=2e-5)
    rho_edge = math.exp(math.acosh(1 / 0.999))       # 2 rho / (1 + rho^2) = 0.999
    assert res["band"]["r_low"] / res["r_star"] == pytest.approx(1 / rho_edge, rel=1e-3)
    assert res["band"]["r_high"] / res["r_star"] == pytest.approx(rho_edge, rel=1e-3)


def test_flatness_band_and_curve_are_consistent(plunge):
    assert set(plunge) == KEYS and plunge["unimodal"] and not plunge["at_bound"]
    assert plunge["model"] == "nfom" and plunge["evaluations"] > 0
    band = plunge["band"]
    assert band["r_low"] < plunge["r_star"] < band["r_high"]
    # within the band the loss is at most the tolerance, just outside it more
    for row in plunge["curve"]:
        inside = band["r_low"] <= row["r"] <= band["r_high"]
        assert (row["relative"] >= -band["tolerance"]) == inside, row
        assert row["relative"] <= 1e-12
    assert [f["factor"] for f in plunge["flatness"]] == [0.9, 1.1]
    assert all(-1e-2 < f["relative"] < -band["tolerance"] for f in plunge["flatness"])
    # the curve rises to r* and falls after it
    powers = [row["mean_power"] for row in plunge["curve"]]
    top = int(np.argmax(powers))
    assert np.all(np.diff(powers[:top + 1]) > 0) and np.all(np.diff(powers[top:]) < 0)


@pytest.mark.parametrize("kwargs, words", [
    ({"chi": 0.0}, "chi = 0"), ({"mounting": "none"}, "needs a harvester"),
    ({"mounting": "wing"}, "mounting"), ({"u_star": -1.0}, "u_star"),
    ({"bounds": (3.0, 1.0)}, "low < high"), ({"bounds": (0.0, 1.0)}, "bounds[0]"),
    ({"r_start": 5000.0}, "r_start"), ({"span": 1.0}, "span"), ({"points": 1}, "points"),
    ({"tolerance": math.nan}, "tolerance")])
def test_bad_input_is_refused_with_a_reason(kwargs, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        optimum_load(**{"chi": 1.0, **kwargs})


def test_cli_json_and_text_and_the_optimum_moves_with_the_flow(capsys, plunge):
    assert main(["optimum-load", "--mounting", "plunge", "--chi", "1.0", "--u-star", "7",
                 "7.5", "--points", "3", "--json"]) == 0
    cases = json.loads(capsys.readouterr().out)["cases"]
    assert [c["u_star"] for c in cases] == [7.0, 7.5] and set(cases[0]) == KEYS
    assert cases[0]["r_star"] == pytest.approx(plunge["r_star"], rel=1e-4)
    slow, fast = cases
    assert fast["r_star"] < slow["r_star"] and fast["mean_power"] > slow["mean_power"]
    assert main(["optimum-load", "--chi", "1.0", "--points", "3"]) == 0
    out = capsys.readouterr().out
    assert f"r* = {plunge['r_star']:.5f}" in out and "flatness" in out
    assert "within 0.1 % of P*" in out
    assert main(["optimum-load", "--chi", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "chi = 0" in err
