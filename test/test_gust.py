"""The gust input against the classical results: Küssner's sharp-edged gust, the Sears
function, the quarter-chord centre of pressure, and the inertness of w_g = 0.

The references are written here from the literature (Küssner's two-exponential function
of the paper, Section 2.1; Sears' function in its Bessel form, e.g. Bisplinghoff, Ashley
& Halfman, Aeroelasticity, 1955, section 5-7), not taken from the package.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.special import hankel2, jv

from harvester_sim.linear.response import frequency_response, linear_march
from harvester_sim.march import initial_state, integrate
from harvester_sim.model import (
    BASELINE,
    Aerodynamics,
    Harvester,
    PolynomialSystem,
    Section,
    matrices,
    nfom,
)
from harvester_sim.model.system import ALPHA, GUST, XI
from harvester_sim.reduction import nrom

AERO = Aerodynamics()
P3, P4, E3, E4 = 0.5792, 0.4208, 0.1393, 1.802     # the paper's Küssner coefficients
LAGS = slice(12, 14)                                 # w7, w8


def kussner(tau):
    """psi(tau) = 1 - psi3 e^{-eps3 tau} - psi4 e^{-eps4 tau} (paper Section 2.1)."""
    return 1.0 - P3 * np.exp(-E3 * tau) - P4 * np.exp(-E4 * tau)


def sears_leading_edge(k):
    """Sears' function S(k) = [J0 - i J1] C + i J1 (gust phase at mid-chord), with
    Theodorsen's C(k) = H1(2) / (H1(2) + i H0(2)), referred to the gust at the leading
    edge, which it reaches one semi-chord (tau = 1) earlier: S e^{-ik}."""
    c = hankel2(1, k) / (hankel2(1, k) + 1j * hankel2(0, k))
    return ((jv(0, k) - 1j * jv(1, k)) * c + 1j * jv(1, k)) * np.exp(-1j * k)


def two_lag_sears(k):
    """The frequency response of the two-lag Küssner function itself, i k psi_hat(i k)."""
    return P3 * E3 / (1j * k + E3) + P4 * E4 / (1j * k + E4) + (1.0 - P3 - P4)


def fixed_aerofoil(section=Section(), harvester=Harvester(), u_star=6.0):
    """The fixed (clamped) aerofoil in a gust, from the NFOM's own A and B: the lag states
    w7, w8 evolve, and the load the clamp holds is the aerodynamic force of the q'' rows,
    F = M (A[q'', w7:w8] w + B[q'', gust] w_g) per normalised row (RHS, plunge positive
    down). Returns (a_ll, b_l, load(w, w_g) -> (..., 3))."""
    system = nfom(u_star, section, AERO, harvester)
    m = matrices(u_star, section, AERO, harvester).M
    a_ll, b_l = system.a[LAGS, LAGS], system.b[LAGS, GUST]

    def load(w, w_g):
        acc = np.asarray(w) @ system.a[3:6, LAGS].T + np.multiply.outer(w_g, system.b[3:6, GUST])
        return acc @ m.T
    return a_ll, b_l, load


def lift_over_2pi(plunge_load, mu=100.0):
    """C_L / (2 pi): the lift is up, the plunge row down; the row is normalised by
    m U^2 / b, so C_L = L / (rho U^2 b) = -pi mu F_xi."""
    return -math.pi * mu * plunge_load / (2.0 * math.pi)


def test_sharp_edged_gust_lift_is_kussners_function():
    # exact march of the lag states (zero-order hold is exact for a step), lift from the
    # model's A and B, against the closed form to 1e-10
    a_ll, b_l, load = fixed_aerofoil()
    dt, n = 0.05, 4000
    e = scipy.linalg.expm(np.block([[a_ll, b_l[:, None]], [np.zeros((1, 3))]]) * dt)
    w, ws = np.zeros(2), []
    for _ in range(n):
        w = e[:2, :2] @ w + e[:2, 2]
        ws.append(w)
    tau = dt * np.arange(1, n + 1)
    lift = lift_over_2pi(load(np.array(ws), np.ones(n))[:, 0])
    assert np.max(np.abs(lift - kussner(tau))) < 1e-10
    assert lift[-1] == pytest.approx(1.0, abs=1e-10)   # the steady lift of a gust angle w_g


def test_gust_lift_acts_at_the_quarter_chord():
    # classical: the lift of a penetrating gust acts at the quarter chord, so about an
    # elastic axis at a (x/b from mid-chord) the nose-up moment is (1/2 + a) b L. With the
    # pitch row normalised by m b^2 r_alpha^2 (U/b)^2 and the plunge row by m b (U/b)^2:
    # F_alpha = -(1/2 + a) F_xi / r_alpha^2 (plunge positive down). The flap row has none.
    for a in (-0.5, -0.3, 0.2):
        section = Section(a_h=a)
        _, _, load = fixed_aerofoil(section)
        f = load(np.array([[0.7, -0.2], [1.3, 0.4]]), np.array([0.1, -0.05]))
        # atol: the rounding of M M^-1 at the scale of the load (a = -1/2 has no moment:
        # the LAPACK build leaves ~1e-18 there)
        np.testing.assert_allclose(f[:, 1], -(0.5 + a) * f[:, 0] / section.r_alpha ** 2,
                                   rtol=1e-12, atol=1e-15 * np.abs(f[:, 0]).max())
        assert np.all(np.abs(f[:, 2]) < 1e-13 * np.abs(f[:, 0]))   # rounding through M M^-1
        mats = matrices(6.0, section)
        assert np.all(mats.W[2, 6:] == 0.0) and mats.E[2, GUST] == 0.0


K_GRID = np.geomspace(0.01, 2.0, 400)


def _code_sears(k):
    """The fixed aerofoil's lift per unit sinusoidal gust at the leading edge, from the
    model: (i k - A_ll)^{-1} B_l for the lags, then the clamp load."""
    a_ll, b_l, load = fixed_aerofoil()
    w = np.array([np.linalg.solve(1j * kk * np.eye(2) - a_ll, b_l) for kk in k])
    return lift_over_2pi(load(w, np.ones(k.size))[:, 0])


def test_sinusoidal_gust_against_the_sears_function():
    code = _code_sears(K_GRID)
    exact = sears_leading_edge(K_GRID)
    approx = two_lag_sears(K_GRID)
    # the model is the two-lag Küssner approximation, to rounding
    assert np.max(np.abs(code - approx)) < 1e-12
    # and the approximation itself allows this much against Sears, k in [0.01, 2]
    bound = np.abs(approx - exact)
    assert bound.max() == pytest.approx(0.0663, abs=5e-4)            # at k = 2
    assert np.all(np.abs(code - exact) <= bound + 1e-12)
    amp = np.abs(code) / np.abs(exact) - 1.0
    phase = np.degrees(np.angle(code / exact))
    assert -0.076 < amp.min() and amp.max() < 0.131                  # -7.5 % .. +13.1 %
    assert -11.0 < phase.min() and phase.max() < 3.2                 # degrees
    # the reference point matters: against the mid-chord phase the error is ~ k rad
    mid = sears_leading_edge(K_GRID) * np.exp(1j * K_GRID)
    assert np.degrees(np.abs(np.angle(code / mid))).max() > 100.0


@pytest.mark.parametrize("k", [0.1, 1.0])
def test_marched_fixed_aerofoil_reproduces_the_sears_response(k):
    # the same lift from a time march (Heun, the package's march with held inputs) of the
    # lag subsystem, amplitude and phase fitted over whole periods after the transient
    a_ll, b_l, load = fixed_aerofoil()
    lags = PolynomialSystem(a=a_ll, g=np.zeros((2, 1)), p=np.zeros((1, 2)), coeffs=[[0.0, 0.0]],
                            b=b_l[:, None])
    dt = 0.005
    period = 2 * math.pi / k
    n = int(round(60 * period / dt))
    tau_mid = dt * (np.arange(n) + 0.5)
    _, ws = integrate(lags, np.zeros(2), n, dt, inputs=np.sin(k * tau_mid)[:, None])
    tau = dt * np.arange(1, n + 1)
    lift = lift_over_2pi(load(ws, np.sin(k * tau_mid))[:, 0])
    keep = tau > tau[-1] - 20 * period
    basis = np.column_stack([np.sin(k * tau[keep]), np.cos(k * tau[keep])])
    (s, c), *_ = np.linalg.lstsq(basis, lift[keep], rcond=None)
    response = complex(s, c)             # lift = Im[H e^{ik tau}] = Re H sin + Im H cos
    assert response == pytest.approx(two_lag_sears(np.array([k]))[0], abs=2e-5)


def test_no_gust_leaves_the_kussner_states_and_the_march_untouched():
    # w_g = 0: the Küssner lags stay exactly zero, and a march with zero inputs is the
    # march without inputs, bit for bit (NFOM and NROM)
    for system in (nfom(7.0), nrom(7.0), nfom(6.5, harvester=BASELINE)):
        x0 = initial_state(system)
        _, free = integrate(system, x0, 5000, record_every=10)
        _, zero = integrate(system, x0, 5000, record_every=10, inputs=np.zeros((500, 2)))
        assert np.array_equal(free, zero)
        if system.basis is None:
            assert np.all(free[:, LAGS] == 0.0)


def test_static_response_to_a_steady_gust():
    # analytic: a steady gust angle w_g gives the steady lift 2 pi w_g at the quarter chord
    # (the elastic axis); the plunge displacement itself draws no steady lift, so only
    # the plunge spring holds it: xi = -(2/mu) w_g / (omega/U*)^2, alpha = delta = 0
    u, w0 = 6.0, 0.01
    for h in (Harvester(), BASELINE, Harvester("pitch", 0.5, 3.0)):
        system = nfom(u, harvester=h)
        static = -np.linalg.solve(system.a, system.b[:, GUST] * w0)
        assert static[XI] == pytest.approx(-(2 / 100) * w0 / (0.2 / u) ** 2, rel=1e-10)
        assert abs(static[ALPHA]) < 1e-14 and abs(static[2]) < 1e-14
    x = linear_march(nfom(u), np.zeros(15), np.tile([w0, 0.0], (20000, 1)), 0.05)
    assert x[-1, XI] == pytest.approx(-0.18, rel=1e-6)


def test_every_nrom_feels_the_gust_through_its_projection():
    # W^T B: the retained structural modes take the gust through the w7/w8 components of
    # their left eigenvectors; with the full basis the NROM is the NFOM in modal
    # coordinates, so its frequency response is the NFOM's
    full = nfom(6.0)
    for basis in ("critical,second", "critical,second,electrical", "full"):
        system = nrom(6.0, basis=basis)
        assert system.b.shape == (system.n, 2)
        np.testing.assert_allclose(system.b, system.projector @ full.b, rtol=1e-14, atol=1e-18)
    h_full = frequency_response(full, [0.05, 0.0845, 0.2])
    h_rom = frequency_response(nrom(6.0, basis="full"), [0.05, 0.0845, 0.2])
    np.testing.assert_allclose(h_rom, h_full, rtol=1e-9, atol=1e-12)
