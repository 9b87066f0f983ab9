"""The Heun march: compiled kernel and numpy fallback against the reference, analytic limits,
and the limit-cycle measurement on signals whose answer is known in closed form."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harvester_sim.march import initial_state, integrate, integrate_batch, integrate_reference
from harvester_sim.march.kernel import HAVE_NUMBA
from harvester_sim.march.measure import measure_cycle
from harvester_sim.model import BASELINE, Harvester, PolynomialSystem, Section, nfom

BACKENDS = ["numpy"] + (["numba"] if HAVE_NUMBA else [])


def plunge(u_star=7.0, chi=0.2, r=1.0):
    return nfom(u_star, harvester=Harvester("plunge", chi, r))


@pytest.mark.parametrize("backend", BACKENDS)
def test_fast_march_matches_reference(backend):
    # 20000 steps (one block, 1000 tau) from the paper's start, through the growth onto the cycle
    system = plunge()
    x0 = initial_state(system)
    x_ref, s_ref = integrate_reference(system, x0, 20000, record_every=7)
    x_end, samples = integrate(system, x0, 20000, record_every=7, backend=backend)
    assert samples.shape == s_ref.shape == (20000 // 7, 15)
    assert np.max(np.abs(samples - s_ref)) < 1e-12
    assert np.max(np.abs(x_end - x_ref)) < 1e-12
    assert np.max(np.abs(s_ref[:, 1])) > 0.02  # the march did reach a large amplitude


def test_batch_of_mixed_cases_matches_reference():
    # different U*, chi, r, mounting in one batch; one case with extra springs (cubic plunge,
    # quintic pitch), so spring padding is exercised
    rich = nfom(7.5, section=Section(beta_xi=20.0, beta_alpha5=300.0),
                harvester=Harvester("pitch", 0.5, 3.0))
    systems = [plunge(6.4), plunge(8.0, 1.0, 0.3), rich, nfom(7.0, harvester=Harvester("flap", 0.1, 10))]
    assert rich.g.shape[1] == 2
    x0 = np.array([initial_state(s, 2e-2) for s in systems])
    x_end, samples = integrate_batch(systems, x0, 4000, record_every=1000)
    assert samples.shape == (4, 4, 15)
    for c, s in enumerate(systems):
        x_ref, s_ref = integrate_reference(s, x0[c], 4000, record_every=1000)
        assert np.max(np.abs(samples[:, c] - s_ref)) < 1e-12
        assert np.max(np.abs(x_end[c] - x_ref)) < 1e-12
        # a batch of one gives the same bits as the case inside a batch
        assert np.array_equal(integrate(s, x0[c], 4000)[0], x_end[c])


def test_heun_amplification_factor_of_a_linear_system():
    # analytic limit: on x' = A x, n Heun steps are (I + dt A + dt^2 A^2 / 2)^n exactly
    rng = np.random.default_rng(1)
    a = rng.normal(size=(5, 5)) * 0.3 - np.eye(5)
    linear = PolynomialSystem(a=a, g=np.zeros((5, 1)), p=np.zeros((1, 5)), coeffs=[[0.0, 0.0]])
    x0 = rng.normal(size=5)
    dt, n = 0.05, 200
    w, v = np.linalg.eig(a)
    amp = (1 + dt * w + (dt * w) ** 2 / 2) ** n
    exact = (v @ (amp * np.linalg.solve(v, x0))).real
    for backend in BACKENDS:
        assert np.allclose(integrate(linear, x0, n, dt, backend=backend)[0], exact,
                           rtol=0, atol=1e-13)


def test_fourteen_state_baseline_and_record_every():
    system = nfom(7.0, harvester=BASELINE)
    x0 = initial_state(system)
    assert x0.shape == (14,) and x0[1] == 1e-3 and np.count_nonzero(x0) == 1
    x_end, samples = integrate(system, x0, 10, record_every=3)
    _, every = integrate(system, x0, 10)
    assert samples.shape == (3, 14)
    assert np.array_equal(samples, every[[2, 5, 8]])  # samples[i] = after (i+1)*3 steps
    assert np.array_equal(x_end, every[-1])


@pytest.mark.parametrize("kwargs, message", [
    ({"n_steps": -1}, "n_steps"), ({"n_steps": 2.5}, "n_steps"), ({"dt": 0.0}, "dt"),
    ({"record_every": 0}, "record_every"), ({"x0": np.zeros(3)}, "shape"),
    ({"x0": np.full(15, np.nan)}, "finite"), ({"backend": "cuda"}, "backend"),
])
def test_bad_input_raises_value_error(kwargs, message):
    args = {"x0": np.zeros(15), "n_steps": 10, "dt": 0.05, "record_every": 1}
    args.update(kwargs)
    backend = args.pop("backend", None)
    with pytest.raises(ValueError, match=message):
        integrate(plunge(), args.pop("x0"), backend=backend, **args)


def test_batch_needs_equal_dimension():
    with pytest.raises(ValueError, match="same state dimension"):
        integrate_batch([plunge(), nfom(7.0, harvester=BASELINE)], np.zeros((2, 15)), 5)


def test_numpy_fallback_without_numba():
    code = ("import sys; sys.modules['numba'] = None\n"
            "import numpy as np\n"
            "from harvester_sim.march import integrate, integrate_reference, initial_state\n"
            "from harvester_sim.march.kernel import HAVE_NUMBA\n"
            "from harvester_sim.model import nfom\n"
            "assert not HAVE_NUMBA\n"
            "s = nfom(7.0); x0 = initial_state(s)\n"
            "d = np.abs(integrate(s, x0, 500)[1] - integrate_reference(s, x0, 500)[1]).max()\n"
            "print(d)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert float(out.stdout) < 1e-12


# --- measurement on closed-form signals -------------------------------------------------

def _signals(t, alpha, v, xi=None, delta=None):
    x = np.zeros((t.size, 15))
    x[:, 1], x[:, 14] = alpha, v
    x[:, 0] = 0 if xi is None else xi
    x[:, 2] = 0 if delta is None else delta
    return x


def test_measure_sine():
    period, amp = 74.0, 0.05
    t = np.arange(1, 20001) * 0.05
    phase = 2 * np.pi * t / period
    x = _signals(t, 0.02 * np.sin(phase + 0.3), amp * np.sin(phase), 0.1 * np.cos(phase))
    m = measure_cycle(t, x, chi=0.5, r=2.0, mounting="pitch")
    cycles = 12  # upward crossings of v at 74, 148, ..., 962
    assert m["cycles"] == cycles
    assert m["period"] == pytest.approx(period, rel=1e-6)
    assert m["omega"] == pytest.approx(2 * np.pi / period, rel=1e-6)
    assert m["v"] == pytest.approx(amp, rel=1e-5)
    assert m["xi"] == pytest.approx(0.1, rel=1e-5)
    assert m["alpha_deg"] == pytest.approx(math.degrees(0.02), rel=1e-5)
    # mean of chi v^2 / r over whole cycles: chi amp^2 / (2 r); common reference x r_alpha^2
    assert m["mean_power"] == pytest.approx(0.5 * amp ** 2 / 2.0 / 2, rel=1e-4)
    assert m["mean_power_ref"] == pytest.approx(m["mean_power"] * 0.25, rel=1e-12)
    assert m["crest_factor"] == pytest.approx(math.sqrt(2), rel=1e-4)
    assert m["period_two"] is False


def test_measure_period_two_and_too_short():
    t = np.arange(1, 40001) * 0.05
    base = np.sin(2 * np.pi * t / 75.0)
    sub = 0.02 * np.sin(np.pi * t / 75.0)      # half frequency: alternating peaks
    growing = (1 + 1e-5 * t) * base             # slowly drifting amplitude: not period two
    for v, expected in ((base + sub, True), (growing, False), (base, False)):
        m = measure_cycle(t, _signals(t, v, v), chi=0.2, r=1.0, mounting="plunge")
        assert m["period_two"] is expected
    short = t[:1000]  # 50 tau: no whole cycle
    assert measure_cycle(short, _signals(short, base[:1000], base[:1000]),
                         chi=0.2, r=1.0, mounting="plunge") is None


def test_measure_without_harvester_uses_pitch():
    t = np.arange(1, 10001) * 0.05
    alpha = 0.01 * np.sin(2 * np.pi * t / 50.0)
    m = measure_cycle(t, _signals(t, alpha, 0.0)[:, :14], chi=0.0, r=1.0, mounting="none")
    assert m["period"] == pytest.approx(50.0, rel=1e-6)
    assert m["v"] is None and m["mean_power"] is None
    with pytest.raises(ValueError, match="x_full"):
        measure_cycle(t, _signals(t, alpha, 0.0), chi=0.0, r=1.0, mounting="none")


# --- the compiled kernel on random systems ------------------------------------------------

@pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")
@settings(max_examples=30, deadline=None, derandomize=True)
@given(st.sampled_from([(3, 1, (3,)), (6, 2, (1, 3, 5))]), st.integers(0, 2 ** 32 - 1),
       st.integers(1, 9))
def test_compiled_kernel_on_random_systems(shape, seed, every):
    # each shape has its own compiled kernel: against the reference step, and inputs of
    # zero against none bit for bit
    n, k, powers = shape
    rng = np.random.default_rng(seed)
    system = PolynomialSystem(a=rng.normal(size=(n, n)) * 0.3 - np.eye(n),
                              g=rng.normal(size=(n, k)) * 0.1, p=rng.normal(size=(k, n)),
                              coeffs=rng.normal(size=(k, len(powers))), powers=powers,
                              b=rng.normal(size=(n, 2)))
    x0 = rng.normal(size=n) * 0.1
    u = rng.normal(size=(-(-60 // every), 2)) * 0.1
    x_ref, s_ref = integrate_reference(system, x0, 60, record_every=every, inputs=u)
    x_end, samples = integrate(system, x0, 60, record_every=every, inputs=u, backend="numba")
    assert np.allclose(samples, s_ref, rtol=0, atol=1e-12)
    assert np.allclose(x_end, x_ref, rtol=0, atol=1e-12)
    free = integrate(system, x0, 60, record_every=every, backend="numba")
    zero = integrate(system, x0, 60, record_every=every, inputs=np.zeros(2), backend="numba")
    assert all(np.array_equal(a, b) for a, b in zip(free, zero))
