"""Dryden turbulence: the shaping filter and the generated sequence against the Dryden
spectrum and autocorrelation (MIL-HDBK-1797 / MIL-F-8785C, written out here), and the
seeded generator's reproducibility chunk by chunk."""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.signal import welch

from harvester_sim.model.turbulence import Dryden, DrydenGenerator


def dryden_psd(sigma, length, k):
    """MIL-HDBK-1797 vertical Dryden PSD, one-sided, over spatial frequency Omega [rad/m]:
    Phi_w = sigma^2 (L / pi) (1 + 3 (L Omega)^2) / (1 + (L Omega)^2)^2 (int_0^inf = sigma^2);
    in semi-chords (L -> L/b, Omega -> k/b) and per U (sigma -> sigma_w / U)."""
    x2 = (length * k) ** 2
    return sigma ** 2 * length / math.pi * (1 + 3 * x2) / (1 + x2) ** 2


def dryden_correlation(sigma, length, s):
    """Its autocorrelation R(s) = sigma^2 (1 - s / (2 L)) e^{-s / L}."""
    return sigma ** 2 * (1 - s / (2 * length)) * np.exp(-s / length)


def test_the_literature_forms_agree():
    # the PSD integrates to sigma^2 and is the cosine transform of R (checks the test's
    # own references against each other)
    sigma, length = 0.02, 7.0
    k = np.linspace(0.0, 2000.0, 2_000_001)
    assert np.trapezoid(dryden_psd(sigma, length, k), k) == pytest.approx(sigma ** 2, rel=1e-4)
    s = np.linspace(0.0, 40 * length, 400_001)
    for kk in (0.0, 0.05, 0.3):
        ft = 2 / math.pi * np.trapezoid(dryden_correlation(sigma, length, s) * np.cos(kk * s), s)
        assert ft == pytest.approx(dryden_psd(sigma, length, kk), rel=1e-6)


@pytest.mark.parametrize("sigma, length", [(0.01, 10.0), (0.05, 0.7), (0.003, 250.0)])
def test_shaping_filter_has_the_dryden_spectrum_and_variance(sigma, length):
    d = Dryden(sigma, length)
    a, b, c = d.shaping_filter()
    k = np.geomspace(1e-4, 1e2, 200)
    h = np.array([(c @ np.linalg.solve(1j * kk * np.eye(2) - a, b))[0, 0] for kk in k])
    np.testing.assert_allclose(np.abs(h) ** 2 / math.pi, dryden_psd(sigma, length, k), rtol=1e-12)
    np.testing.assert_allclose(d.psd(k), dryden_psd(sigma, length, k), rtol=1e-13)
    p = d.stationary_covariance()
    np.testing.assert_allclose(a @ p + p @ a.T + b @ b.T, 0.0, atol=1e-12 * np.abs(p).max())
    assert (c @ p @ c.T)[0, 0] == pytest.approx(sigma ** 2, rel=1e-13)


@pytest.mark.parametrize("dt", [0.05, 1.4, 30.0])
def test_sampled_sequence_has_exactly_the_dryden_autocorrelation(dt):
    # the exact discretisation: the sampled process's autocovariance at lag j dt is
    # C Phi^j P C^T; it must equal R(j dt) for any output step dt
    sigma, length = 0.01, 10.0
    d = Dryden(sigma, length)
    _, _, c = d.shaping_filter()
    decay, q = d.discrete(dt)
    phi = decay * np.array([[1.0, 0.0], [dt, 1.0]])
    np.testing.assert_allclose(phi, scipy.linalg.expm(d.shaping_filter()[0] * dt), rtol=1e-13)
    p = d.stationary_covariance()
    np.testing.assert_allclose(phi @ p @ phi.T + q, p, rtol=1e-12, atol=1e-14 * np.abs(p).max())
    lags = np.arange(0, int(60 * length / dt) + 1)
    cov = [(c @ np.linalg.matrix_power(phi, j) @ p @ c.T)[0, 0] for j in lags]
    np.testing.assert_allclose(cov, dryden_correlation(sigma, length, lags * dt),
                               atol=1e-12 * sigma ** 2)


@pytest.mark.parametrize("dt, length", [(0.05, 10.0), (0.5, 0.1), (1.5, 0.1), (3.0, 0.1),
                                        (5.0, 0.1), (40.0, 1.0)])
def test_noise_covariance_is_the_integral_over_the_step(dt, length):
    # Q_d = int_0^dt e^{A s} B B^T e^{A^T s} ds, with e^{A s} B = e^{-s/L} (1, s): by
    # quadrature, on both sides of VAN_LOAN_MAX; and a covariance (Cholesky exists)
    _, q = Dryden(0.02, length).discrete(dt)
    def entry(i, j):
        return scipy.integrate.quad(lambda s: math.exp(-2 * s / length) * s ** (i + j),
                                    0.0, dt, epsabs=0.0, epsrel=1e-13, limit=200)[0]
    expected = np.array([[entry(0, 0), entry(0, 1)], [entry(1, 0), entry(1, 1)]])
    np.testing.assert_allclose(q, expected, rtol=1e-9)
    np.linalg.cholesky(q)


def test_generated_sequence_matches_the_spectrum_and_variance():
    # statistics of one long seeded realisation (10^6 samples, 10^5 length scales)
    sigma, length, dt = 0.01, 5.0, 0.5
    w = Dryden(sigma, length).generator(dt, seed=7).sample(1_000_000)
    assert np.mean(w) == pytest.approx(0.0, abs=0.01 * sigma)
    assert np.var(w) == pytest.approx(sigma ** 2, rel=0.02)        # ~6 standard errors
    for lag in (1, 5, 20):
        r = np.mean(w[:-lag] * w[lag:])
        assert r == pytest.approx(dryden_correlation(sigma, length, lag * dt), abs=0.02 * sigma ** 2)
    f, pf = welch(w, fs=1.0 / dt, nperseg=4096)
    k, pk = 2 * math.pi * f, pf / (2 * math.pi)                     # per unit k, one-sided
    edges = np.geomspace(0.02, 1.0, 8)
    for lo, hi in zip(edges[:-1], edges[1:]):
        band = (k >= lo) & (k < hi)
        ratio = pk[band].mean() / dryden_psd(sigma, length, k[band]).mean()
        assert ratio == pytest.approx(1.0, abs=0.06), (lo, hi)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 32), dt=st.floats(0.001, 5.0), length=st.floats(0.1, 1000.0),
       chunks=st.lists(st.integers(0, 300), min_size=1, max_size=12))
@example(seed=0, dt=0.75, length=0.5, chunks=[1, 1])    # chunks of one step
@example(seed=0, dt=5.0, length=0.1, chunks=[0])         # dt / L = 50: Q_d not from Van Loan
def test_chunks_join_bit_for_bit(seed, dt, length, chunks):
    d = Dryden(0.02, length)
    whole = d.generator(dt, seed).sample(sum(chunks))
    gen = d.generator(dt, seed)
    parts = np.concatenate([gen.sample(n) for n in chunks])
    assert np.array_equal(parts, whole)
    assert gen.count == sum(chunks)


def test_state_resumes_the_sequence_and_seeds_differ():
    gen = Dryden(0.01, 10.0).generator(0.05, seed=3)
    gen.sample(1234)
    snapshot = gen.state()
    ahead = gen.sample(500)
    resumed = DrydenGenerator.from_state(snapshot)
    assert np.array_equal(resumed.sample(500), ahead)
    assert resumed.count == gen.count == 1734
    a = Dryden(0.01, 10.0).generator(0.05, seed=3).sample(100)
    assert np.array_equal(a, Dryden(0.01, 10.0).generator(0.05, seed=3).sample(100))
    assert not np.array_equal(a, Dryden(0.01, 10.0).generator(0.05, seed=4).sample(100))
    assert np.all(Dryden(0.0, 10.0).generator(0.05, seed=3).sample(10) == 0.0)


@pytest.mark.parametrize("make, match", [
    (lambda: Dryden(-0.01, 10.0), "intensity"), (lambda: Dryden(0.01, 0.0), "length_scale"),
    (lambda: Dryden(float("nan"), 1.0), "intensity"), (lambda: Dryden(0.01, 1.0).generator(0.0, 1), "dt"),
    (lambda: Dryden(0.01, 1.0).generator(0.05, -1), "seed"),
    (lambda: Dryden(0.01, 1.0).generator(0.05, 1.5), "seed"),
    (lambda: Dryden(0.01, 1.0).generator(0.05, 1).sample(-1), "n must"),
])
def test_bad_input_raises_value_error(make, match):
    with pytest.raises(ValueError, match=match):
        make()
