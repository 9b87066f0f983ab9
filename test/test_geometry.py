"""The drawn section against the kinematics of doc/model.md section 1 (no ROS).

The reference positions are written out here from the definitions, independently of the
module: the elastic axis at x/b = a moves to (a, -xi) (xi positive down), the main part
turns nose up by alpha about it, the flap turns by alpha + delta about the hinge at x/b = c
that the main part carries. A nose-up turn by theta takes a chord-wise body vector (d, 0)
to (d cos theta, -d sin theta).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harvester_sim.model.geometry import (
    NEGATIVE,
    NEUTRAL,
    POSITIVE,
    half_thickness,
    outline,
    section_geometry,
    section_label,
    voltage_colour,
)
from harvester_sim.model.parameters import Section

A, C = -0.5, 0.5
TOL = 1e-12
angles = st.floats(-0.6, 0.6)
plunges = st.floats(-0.5, 0.5)


def state(xi, alpha, delta, v=0.0):
    x = np.zeros(15)
    x[:3] = xi, alpha, delta
    x[14] = v
    return x


def expected(xi, alpha, delta, a=A, c=C):
    """Leading edge, elastic axis, hinge, trailing edge from the definitions."""
    ea = np.array([a, -xi])
    le = ea + (-1.0 - a) * np.array([math.cos(alpha), -math.sin(alpha)])
    hinge = ea + (c - a) * np.array([math.cos(alpha), -math.sin(alpha)])
    te = hinge + (1.0 - c) * np.array([math.cos(alpha + delta), -math.sin(alpha + delta)])
    return le, ea, hinge, te


@settings(max_examples=300, deadline=None)
@given(plunges, angles, angles)
def test_edges_axis_and_hinge_follow_the_kinematics(xi, alpha, delta):
    g = section_geometry(state(xi, alpha, delta), "plunge")
    for got, want in zip((g.leading_edge, g.elastic_axis, g.hinge, g.trailing_edge),
                         expected(xi, alpha, delta)):
        np.testing.assert_allclose(got, want, rtol=0, atol=TOL)
    # the drawn outlines end exactly there: the first vertex of the main part is the
    # leading edge, the tip of the flap is the trailing edge
    shape = outline(A, C)
    np.testing.assert_allclose(g.main_outline[0], g.leading_edge, rtol=0, atol=TOL)
    np.testing.assert_allclose(g.flap_outline[shape.flap_tip], g.trailing_edge, rtol=0, atol=TOL)


@settings(max_examples=100, deadline=None)
@given(plunges, angles, angles, st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))
def test_another_geometry_and_offset(xi, alpha, delta, a_shift, c_shift):
    a, c = -0.5 + a_shift, 0.55 + c_shift
    offset = np.array([3.0, -0.25])
    g = section_geometry(state(xi, alpha, delta), "pitch", section=Section(a_h=a, c=c),
                         offset=offset)
    for got, want in zip((g.leading_edge, g.elastic_axis, g.hinge, g.trailing_edge),
                         expected(xi, alpha, delta, a, c)):
        np.testing.assert_allclose(got, want + offset, rtol=0, atol=TOL)


@settings(max_examples=200, deadline=None)
@given(plunges, angles, angles, angles)
def test_the_flap_turns_about_the_hinge(xi, alpha, delta1, delta2):
    g1 = section_geometry(state(xi, alpha, delta1), "flap")
    g2 = section_geometry(state(xi, alpha, delta2), "flap")
    # the main part and the hinge do not move with delta
    np.testing.assert_allclose(g1.main_outline, g2.main_outline, rtol=0, atol=TOL)
    np.testing.assert_allclose(g1.hinge, g2.hinge, rtol=0, atol=TOL)
    # every flap point keeps its distance to the hinge and turns by delta2 - delta1
    r1 = g1.flap_outline - g1.hinge
    r2 = g2.flap_outline - g2.hinge
    np.testing.assert_allclose(np.hypot(*r1.T), np.hypot(*r2.T), rtol=0, atol=TOL)
    turn = np.arctan2(r1[:, 1], r1[:, 0]) - np.arctan2(r2[:, 1], r2[:, 0])
    keep = np.hypot(*r1.T) > 1e-6
    np.testing.assert_allclose(np.angle(np.exp(1j * turn[keep])), delta2 - delta1,
                               rtol=0, atol=1e-9)


def test_a_positive_flap_angle_puts_the_trailing_edge_down():
    up = section_geometry(state(0.0, 0.0, 0.0), "flap").trailing_edge
    down = section_geometry(state(0.0, 0.0, 0.2), "flap").trailing_edge
    assert down[1] < up[1] - 0.09 and down[1] == pytest.approx(-(1 - C) * math.sin(0.2), abs=TOL)


@settings(max_examples=200, deadline=None)
@given(plunges, st.floats(1e-3, 0.5), angles, angles)
def test_a_positive_plunge_moves_the_whole_section_down(xi, dxi, alpha, delta):
    g1 = section_geometry(state(xi, alpha, delta), "plunge")
    g2 = section_geometry(state(xi + dxi, alpha, delta), "plunge")
    for part in ("main_outline", "flap_outline", "elastic_axis", "hinge", "leading_edge",
                 "trailing_edge"):
        shift = getattr(g2, part) - getattr(g1, part)
        np.testing.assert_allclose(shift[..., 0], 0.0, rtol=0, atol=TOL)
        np.testing.assert_allclose(shift[..., 1], -dxi, rtol=0, atol=1e-12)
    # the plunge transducer is fixed above and ends at the elastic axis
    np.testing.assert_allclose(g1.transducer[0], g2.transducer[0], rtol=0, atol=TOL)
    np.testing.assert_allclose(g2.transducer[-1], g2.elastic_axis, rtol=0, atol=TOL)


def test_a_positive_pitch_is_nose_up():
    g = section_geometry(state(0.0, 0.1, 0.0), "pitch")
    assert g.leading_edge[1] > 0.04 and g.trailing_edge[1] < -0.14


def test_the_outline_is_a_naca_0012_of_chord_2b():
    shape = outline(A, C)
    main, flap = shape.main + (A, 0.0), shape.flap + (C, 0.0)
    points = np.vstack([main, flap])
    assert points[:, 0].min() == -1.0 and points[:, 0].max() == 1.0
    # maximum thickness 12 % of the chord (0.24 b) near 30 % of the chord
    s = np.linspace(0, 1, 20001)
    thickness = 2 * 2 * half_thickness(s)
    assert thickness.max() == pytest.approx(0.24, rel=2e-3)
    assert s[np.argmax(thickness)] == pytest.approx(0.30, abs=0.01)
    assert half_thickness(1.0) == pytest.approx(0.0, abs=1e-15)
    # the two parts meet at the hinge with the same thickness
    assert np.max(main[:, 0]) == pytest.approx(C) and np.min(flap[:, 0]) == pytest.approx(C)


@settings(max_examples=100, deadline=None)
@given(plunges, angles, angles)
def test_the_torsional_transducers_twist_with_their_degree_of_freedom(xi, alpha, delta):
    pitch = section_geometry(state(xi, alpha, delta), "pitch")
    rest = section_geometry(state(xi, 0.0, delta), "pitch")
    # outer end fixed to the ground, inner end turned with the main part, about the axis
    np.testing.assert_allclose(pitch.transducer[0] - pitch.elastic_axis,
                               rest.transducer[0] - rest.elastic_axis, rtol=0, atol=TOL)
    inner, inner0 = pitch.transducer[-1] - pitch.elastic_axis, rest.transducer[-1] - rest.elastic_axis
    np.testing.assert_allclose(np.hypot(*inner), np.hypot(*inner0), rtol=0, atol=TOL)
    turn = math.atan2(inner0[1], inner0[0]) - math.atan2(inner[1], inner[0])
    assert np.angle(np.exp(1j * turn)) == pytest.approx(alpha, abs=1e-9)
    # the flap coil: outer end with the main part (alpha), inner end with the flap
    flap = section_geometry(state(xi, alpha, delta), "flap")
    outer = flap.transducer[0] - flap.hinge
    inner = flap.transducer[-1] - flap.hinge
    assert math.atan2(-outer[1], outer[0]) == pytest.approx(alpha, abs=1e-9)
    turn = math.atan2(-inner[1], inner[0]) - math.atan2(-outer[1], outer[0])
    assert np.angle(np.exp(1j * turn)) == pytest.approx(delta, abs=1e-9)


def test_no_transducer_without_a_mounting_and_the_voltage_read_from_the_state():
    g = section_geometry(state(0.1, 0.0, 0.0, v=0.25), "none")
    assert g.transducer is None and g.voltage == 0.25
    assert section_geometry([0.1, 0.0, 0.0], "plunge").voltage == 0.0


def test_voltage_colours():
    assert voltage_colour(0.0, 1.0) == pytest.approx(NEUTRAL)
    assert voltage_colour(2.0, 1.0) == pytest.approx(POSITIVE)
    assert voltage_colour(-1.0, 1.0) == pytest.approx(NEGATIVE)
    half = voltage_colour(0.5, 1.0)
    assert all(min(n, p) <= h <= max(n, p) for h, n, p in zip(half, NEUTRAL, POSITIVE))
    assert voltage_colour(0.3, 0.0) == NEUTRAL and voltage_colour(math.nan, 1.0) == NEUTRAL


def test_the_label_names_the_case():
    text = section_label("nrom", {"u_star": 7.5, "mounting": "pitch", "chi": 0.2, "r": 10.0},
                         -0.0123)
    for word in ("NROM", "U* = 7.500", "pitch", "chi = 0.2", "r = 10", "v = -0.0123"):
        assert word in text


@pytest.mark.parametrize("x, mounting, word", [
    ([0.0, math.nan, 0.0], "plunge", "finite"), ([0.0, 0.0], "plunge", "finite"),
    ([0.0, 0.0, 0.0], "wing", "mounting")])
def test_bad_input_is_refused(x, mounting, word):
    with pytest.raises(ValueError, match=word):
        section_geometry(x, mounting)
