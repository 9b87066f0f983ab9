"""The node's ``units`` rule (harvester_sim.live.units, ROS-free): one source of truth
between u_star / flow_speed and r / load_resistance, and the per-sample SI factors."""
from __future__ import annotations

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from harvester_sim.live.parameters import BY_NAME, SI_BY_NAME, defaults
from harvester_sim.live.units import changes, ranges, scales, startup, wing_of
from harvester_sim.model.wing import sample_scales

# the worked example of config/wind_tunnel_wing.yaml: b omega_alpha = 2.5 m/s,
# 1/(omega_alpha C_p) = 400 kohm
WING = {"semichord": 0.1, "air_density": 1.225, "capacitance": 1e-7, "span": 0.5,
        "omega_alpha": 25.0}


def values(**changed) -> dict:
    base = {**defaults(), **{s.name: s.default for s in SI_BY_NAME.values()}, **WING}
    return {**base, **changed}


def test_startup_fills_the_pair_from_the_one_given():
    out = startup(values(u_star=7.0), {"u_star"})
    assert out["flow_speed"] == pytest.approx(17.5, rel=1e-15)
    assert out["load_resistance"] == pytest.approx(4e5, rel=1e-15)
    out = startup(values(flow_speed=20.0, load_resistance=8e5, units="si"),
                  {"flow_speed", "load_resistance"})
    assert out["u_star"] == pytest.approx(8.0, rel=1e-15) and out["r"] == pytest.approx(2.0)


def test_startup_refuses_a_pair_that_disagrees_or_leaves_the_model_range():
    assert startup(values(u_star=7.0, flow_speed=17.5), {"u_star", "flow_speed"})["u_star"] == 7.0
    with pytest.raises(ValueError, match="u_star 7 and flow_speed 20 disagree .* give one"):
        startup(values(u_star=7.0, flow_speed=20.0), {"u_star", "flow_speed"})
    with pytest.raises(ValueError, match=r"flow_speed 100 is u_star = 40 .*\[1, 20\]"):
        startup(values(flow_speed=100.0), {"flow_speed"})
    with pytest.raises(ValueError, match="units must be one of paper, si"):
        startup(values(units="imperial"), set())


def test_paper_units_set_u_star_and_r_and_show_si():
    v = startup(values(), set())
    assert changes(v, {"u_star": 8.0}) == {"u_star": 8.0, "flow_speed": pytest.approx(20.0)}
    assert changes(v, {"r": 2.0}) == {"r": 2.0, "load_resistance": pytest.approx(8e5)}
    with pytest.raises(ValueError, match="flow_speed follows u_star with units paper: set u_star"):
        changes(v, {"flow_speed": 20.0})


def test_si_units_set_flow_speed_and_load_and_u_star_follows():
    v = startup(values(units="si", flow_speed=17.5, load_resistance=4e5),
                {"flow_speed", "load_resistance"})
    assert changes(v, {"flow_speed": 20.0}) == {"flow_speed": 20.0, "u_star": pytest.approx(8.0)}
    with pytest.raises(ValueError, match="r follows load_resistance with units si"):
        changes(v, {"r": 2.0})
    with pytest.raises(ValueError, match=r"flow_speed 60 is u_star = 24 .*\[1, 20\]"):
        changes(v, {"flow_speed": 60.0})
    # a stiffer wing in the same tunnel: the set pair stays, U* and r move
    moved = changes(v, {"omega_alpha": 50.0})
    assert moved["u_star"] == pytest.approx(3.5) and moved["r"] == pytest.approx(2.0)
    assert "flow_speed" not in moved and "load_resistance" not in moved


@settings(max_examples=100, deadline=None)
@given(u_star=st.floats(1.0, 20.0), r=st.floats(1e-3, 1e3), b=st.floats(0.01, 1.0),
       omega_alpha=st.floats(1.0, 100.0), capacitance=st.floats(1e-9, 1e-6))
@example(u_star=1.0, r=1000.0, b=1.0, omega_alpha=1.1, capacitance=1e-9)
@example(u_star=20.0, r=1e-3, b=0.3, omega_alpha=1.1, capacitance=3e-9)
def test_si_start_reproduces_the_paper_case(u_star, r, b, omega_alpha, capacitance):
    """Started in SI from the SI image of a paper case, the node marches that case (at the
    ends of the ranges too: r = 1000 comes back from SI as 1000.0000000000001 here, which
    is the end)."""
    wing = {"semichord": b, "omega_alpha": omega_alpha, "capacitance": capacitance}
    paper = startup(values(u_star=u_star, r=r, **wing), {"u_star", "r"})
    si = startup(values(units="si", flow_speed=paper["flow_speed"],
                        load_resistance=paper["load_resistance"], **wing),
                 {"flow_speed", "load_resistance"})
    assert si["u_star"] == pytest.approx(u_star, rel=1e-12)
    assert si["r"] == pytest.approx(r, rel=1e-12)


def test_scales_only_in_si():
    assert scales(startup(values(), set())) is None
    v = startup(values(units="si", flow_speed=17.5), {"flow_speed"})
    s = scales(v)
    expected = sample_scales(wing_of(v), 7.0)
    assert (s.row == expected.row).all() and s.power == expected.power
    assert s.load_resistance == pytest.approx(4e5)


def test_the_si_table_entries():
    assert SI_BY_NAME["units"].read_only and SI_BY_NAME["units"].listed == ("paper", "si")
    assert SI_BY_NAME["flow_speed"].check(-1.0) and SI_BY_NAME["flow_speed"].check(17.5) is None
    for name in ("semichord", "air_density", "capacitance", "span"):
        spec = BY_NAME[name]
        assert spec.read_only and spec.check(spec.default) is None and spec.check(0.0)


def test_ranges_in_si_are_the_models_through_the_wing():
    r = ranges(values())
    assert r["flow_speed"] == (pytest.approx(2.5), pytest.approx(50.0))          # U* in [1, 20]
    assert r["load_resistance"] == (pytest.approx(400.0), pytest.approx(4e8))    # r in [1e-3, 1e3]
    v = startup(values(units="si"), set())
    for name, (low, high) in r.items():
        assert changes(v, {name: low * 1.0001}) and changes(v, {name: high * 0.9999})
        with pytest.raises(ValueError, match="must lie in"):
            changes(v, {name: high * 1.01})
