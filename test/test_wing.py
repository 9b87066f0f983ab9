"""The physical wing (harvester_sim.model.wing, doc/model.md section 8): the powers of
b, rho, C_p, omega_alpha and the span in U, R, V and P, round trips, and checks against
sources the conversions do not use (the dimensional circuit solved analytically, the
paper's common-reference factor, tab:flutter)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from harvester_sim.model import Harvester, Section, power_reference_factor
from harvester_sim.model.system import V
from harvester_sim.model.wing import (
    UNITS,
    Wing,
    from_si,
    sample_scales,
    to_si,
    wing_from_parameters,
)

ROOT = Path(__file__).resolve().parent.parent
WORKED = ROOT / "config" / "wind_tunnel_wing.yaml"


def real(low, high):
    return st.floats(low, high, allow_nan=False, allow_infinity=False, allow_subnormal=False)


positive = real
# magnitudes whose SI image stays a normal float (a subnormal loses digits)
values = real(-1e3, 1e3).filter(lambda x: x == 0.0 or abs(x) > 1e-200)
samples = real(-1.0, 1.0).filter(lambda x: x == 0.0 or abs(x) > 1e-100)   # squared: normal


mountings = st.sampled_from(("plunge", "pitch", "flap"))
wings = st.builds(
    Wing, semichord=positive(1e-3, 10.0), air_density=positive(1e-2, 1e3),
    capacitance=positive(1e-12, 1e-3), omega_alpha=positive(1e-1, 1e3),
    span=positive(1e-2, 1e2),
    section=st.builds(Section, mu=positive(1.0, 1e3), omega=positive(0.05, 2.0),
                      omega_delta=positive(0.5, 10.0), r_alpha=positive(0.1, 1.0),
                      r_delta=positive(0.01, 0.5)),
    harvester=st.builds(Harvester, mounting=mountings, chi=positive(1e-3, 5.0),
                        r=positive(1e-3, 1e3)))

# Exponents of (semichord, air_density, capacitance, omega_alpha, span) in U, R, V, P with
# the dimensionless case held (doc/model.md section 8.4).
POWERS = {"flow_speed": (1, 0, 0, 1, 0), "load_resistance": (0, 0, -1, -1, 0),
          "voltage": (2, 0.5, -0.5, 1, 0.5), "power": (4, 1, 0, 3, 1)}
CONSTANTS = ("semichord", "air_density", "capacitance", "omega_alpha", "span")


def scaled(wing: Wing, name: str, factor: float) -> Wing:
    values = {k: getattr(wing, k) for k in CONSTANTS}
    values[name] *= factor
    return Wing(**values, section=wing.section, harvester=wing.harvester)


def si(wing: Wing, u_star: float, v: float) -> dict:
    h = wing.harvester
    return {"flow_speed": to_si(wing, "flow_speed", u_star),
            "load_resistance": to_si(wing, "load_resistance", h.r),
            "voltage": to_si(wing, "voltage", v), "power": to_si(wing, "power", h.chi * v**2 / h.r)}


@settings(max_examples=200, deadline=None)
@given(wing=wings, index=st.integers(0, 4), factor=positive(0.1, 10.0),
       u_star=positive(1.0, 20.0), v=positive(1e-4, 1.0))
def test_scaling_one_constant_scales_u_r_v_p_by_the_derived_powers(wing, index, factor,
                                                                   u_star, v):
    before = si(wing, u_star, v)
    after = si(scaled(wing, CONSTANTS[index], factor), u_star, v)
    for quantity, exponents in POWERS.items():
        assert after[quantity] / before[quantity] == pytest.approx(
            factor ** exponents[index], rel=1e-12), (quantity, CONSTANTS[index])


@settings(max_examples=200, deadline=None)
@given(wing=wings, quantity=st.sampled_from(sorted(UNITS)),
       values=st.lists(values, min_size=1, max_size=8),
       u_star=positive(1.0, 20.0))
def test_round_trips_si_to_dimensionless_to_si(wing, quantity, values, u_star):
    x_si = np.array(values)
    back = to_si(wing, quantity, from_si(wing, quantity, x_si, u_star=u_star), u_star=u_star)
    np.testing.assert_allclose(back, x_si, rtol=1e-12, atol=0.0)
    x = np.array(values)
    again = from_si(wing, quantity, to_si(wing, quantity, x, u_star=u_star), u_star=u_star)
    np.testing.assert_allclose(again, x, rtol=1e-12, atol=0.0)


@settings(max_examples=100, deadline=None)
@given(wing=wings, v=st.lists(samples, min_size=1, max_size=8),
       chi=st.lists(positive(1e-3, 5.0), min_size=1, max_size=1))
def test_power_is_v_squared_over_r_and_the_papers_common_reference(wing, v, chi):
    """P = V^2/R with V and R converted separately; and P/(s m b^2 omega_alpha^3) is the
    paper's common-reference power (Section 2.2, power_reference_factor)."""
    h = wing.harvester
    v, chi = np.array(v), chi[0]
    p = chi * v**2 / h.r
    power = to_si(wing, "power", p)
    volts = to_si(wing, "voltage", v, chi=chi)
    ohms = to_si(wing, "load_resistance", h.r)
    np.testing.assert_allclose(power, volts**2 / ohms, rtol=1e-12)
    reference = wing.span * wing.mass * wing.semichord**2 * wing.omega_alpha**3
    np.testing.assert_allclose(power / reference,
                               p * power_reference_factor(h.mounting, wing.section), rtol=1e-12)


@settings(max_examples=100, deadline=None)
@given(wing=wings, u_star=positive(2.0, 10.0), omega_tau=positive(1e-3, 2.0),
       amplitude=positive(1e-3, 0.5))
def test_voltage_and_load_match_the_dimensional_circuit(wing, u_star, omega_tau, amplitude):
    """C_p dV/dt + V/R = theta dq/dt driven by q = Q sin(Omega t), solved in SI units
    (steady amplitude theta Omega Q R / sqrt(1 + (Omega R C_p)^2)), against Eq. (circuit)
    v' = q' - v/(U* r) solved in tau and converted."""
    h = wing.harvester
    theta = float(np.sqrt(h.chi * wing.stiffness() * wing.capacitance))
    resistance = to_si(wing, "load_resistance", h.r)
    omega_t = to_si(wing, "frequency", omega_tau, u_star=u_star)
    q_si = to_si(wing, h.mounting, amplitude)
    expected = theta * omega_t * q_si * resistance / math.hypot(
        1.0, omega_t * resistance * wing.capacitance)
    lam = 1.0 / (u_star * h.r)
    v = omega_tau * amplitude / math.hypot(omega_tau, lam)
    assert to_si(wing, "voltage", v) == pytest.approx(expected, rel=1e-12)
    assert h.chi == pytest.approx(theta**2 / (wing.stiffness() * wing.capacitance), rel=1e-12)


@settings(max_examples=100, deadline=None)
@given(wing=wings, u_star=positive(1.0, 20.0),
       x=st.lists(samples, min_size=V + 1, max_size=V + 1))
def test_sample_scales_convert_a_state_row_like_to_si(wing, u_star, x):
    x = np.array(x)
    s = sample_scales(wing, u_star)
    row = s.row * x
    case = {"u_star": u_star}
    expected = [to_si(wing, "plunge", x[0]), x[1], x[2], to_si(wing, "plunge_rate", x[3], **case),
                to_si(wing, "pitch_rate", x[4], **case), to_si(wing, "flap_rate", x[5], **case)]
    np.testing.assert_allclose(row[:6], expected, rtol=1e-13)
    np.testing.assert_array_equal(row[6:V], x[6:V])
    assert row[V] == pytest.approx(to_si(wing, "voltage", x[V]), rel=1e-13)
    assert s.power * x[V]**2 == pytest.approx(row[V]**2 / s.load_resistance, rel=1e-12)
    h = wing.harvester
    assert s.power * x[V]**2 == pytest.approx(
        to_si(wing, "power", h.chi * x[V]**2 / h.r), rel=1e-12)
    assert s.flow_speed == pytest.approx(u_star * wing.semichord * wing.omega_alpha, rel=1e-15)


@settings(max_examples=100, deadline=None)
@given(wing=wings, u_star=positive(1.0, 20.0), p=positive(1e-6, 1.0), tau=positive(1e-3, 1e5))
def test_energy_is_power_times_time(wing, u_star, p, tau):
    """A constant p over tau: E = P t, with P and t converted on their own."""
    case = {"u_star": u_star}
    assert to_si(wing, "energy", p * tau, **case) == pytest.approx(
        to_si(wing, "power", p) * to_si(wing, "time", tau, **case), rel=1e-12)


def test_arrays_broadcast_against_the_case():
    wing = Wing(semichord=0.1, air_density=1.225, capacitance=1e-7, omega_alpha=25.0)
    u = np.array([6.0, 7.0, 8.0])
    np.testing.assert_allclose(to_si(wing, "flow_speed", u), 2.5 * u, rtol=1e-15)
    np.testing.assert_allclose(to_si(wing, "time", 1.0, u_star=u), 1.0 / (25.0 * u), rtol=1e-15)
    chi = np.array([0.0, 0.2, 0.8])
    volts = to_si(wing, "voltage", 0.1, chi=chi)
    assert volts[0] == 0.0 and volts[2] == pytest.approx(2 * volts[1], rel=1e-14)


@pytest.mark.parametrize("bad, word", [
    ({"semichord": 0.0}, "semichord must be > 0"), ({"air_density": -1.0}, "air_density"),
    ({"capacitance": math.nan}, "capacitance must be finite"), ({"span": 0.0}, "span"),
    ({"omega_alpha": True}, "omega_alpha must be a real number"),
    ({"section": "paper"}, "section must be a Section"),
])
def test_bad_wings_are_refused_in_one_line(bad, word):
    values = dict(semichord=0.1, air_density=1.225, capacitance=1e-7, omega_alpha=25.0)
    with pytest.raises(ValueError, match=word.replace("(", r"\(")) as err:
        Wing(**{**values, **bad})
    assert "\n" not in str(err.value)


def test_bad_conversions_are_refused():
    wing = Wing(semichord=0.1, air_density=1.225, capacitance=1e-7, omega_alpha=25.0)
    with pytest.raises(ValueError, match="needs u_star"):
        to_si(wing, "plunge_rate", 1.0)
    with pytest.raises(ValueError, match="u_star must be finite and > 0"):
        to_si(wing, "time", 1.0, u_star=np.array([7.0, -1.0]))
    with pytest.raises(ValueError, match="unknown quantity"):
        to_si(wing, "lift", 1.0)
    with pytest.raises(ValueError, match="no dimensionless image when chi = 0"):
        from_si(wing, "voltage", 1.0, chi=0.0)
    with pytest.raises(ValueError, match="mounting must be one of"):
        to_si(wing, "power", 1.0, mounting="none")


def worked_example() -> Wing:
    return wing_from_parameters(yaml.safe_load(WORKED.read_text())["/**"]["ros__parameters"])


def test_worked_example_flutters_at_the_papers_tab_flutter_speed():
    """tab:flutter (plunge, chi = 0.2, r = 1): U*_F = 6.3069 (doc/model.md; MODEL.md
    6.306942), so the file's wing flutters at 6.306942 b omega_alpha = 15.77 m/s, the
    figure its comments give; the package's flutter analysis agrees."""
    from harvester_sim.linear import nfom_flutter
    wing = worked_example()
    point = nfom_flutter(wing.harvester, 4.0, 10.0, section=wing.section)
    assert point.u_star == pytest.approx(6.306942, abs=1e-6)
    assert to_si(wing, "flow_speed", point.u_star) == pytest.approx(6.306942 * 0.1 * 25.0,
                                                                    rel=1e-6)
    assert round(float(to_si(wing, "flow_speed", point.u_star)), 2) == 15.77


def test_worked_example_power_is_in_milliwatts():
    """The paper-formulation LCO at U* = 7 (doc/model.md section 7: <p> = 4.4974e-4,
    v = 0.06696) in the file's wing: 5.41 mW into 400 kohm, 65.7 V amplitude."""
    wing = worked_example()
    assert to_si(wing, "load_resistance", wing.harvester.r) == pytest.approx(4e5, rel=1e-12)
    assert to_si(wing, "power", 4.4974e-4) == pytest.approx(5.41e-3, rel=1e-3)
    assert to_si(wing, "voltage", 0.06696) == pytest.approx(65.7, rel=1e-3)
    assert round(wing.mass * wing.span, 2) == 1.92
    assert round(wing.stiffness(), 1) == 48.1 and round(float(wing.coupling()) * 1e3, 2) == 0.98


@pytest.mark.parametrize("change, word", [
    ({"semichord": None}, "missing semichord"), ({"capacitance": "1e-7"}, "must be a number"),
    ({"chi": -0.5}, "chi must be >= 0"), ({"mounting": "wing"}, "mounting must be one of"),
])
def test_bad_parameter_sets_are_refused(change, word):
    params = dict(yaml.safe_load(WORKED.read_text())["/**"]["ros__parameters"])
    for key, value in change.items():
        if value is None:
            del params[key]
        else:
            params[key] = value
    with pytest.raises(ValueError, match=word):
        wing_from_parameters(params)
