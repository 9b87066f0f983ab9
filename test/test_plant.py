"""The harvester as a plant: the input matrix against an independent transcription of
Eq. (struct), the flap-moment normalisation, the march with held inputs, the exact linear
responses, and the closed-loop (continuous, sampled, delayed) flap feedback."""
from __future__ import annotations

import json
import math
from functools import partial

import numpy as np
import pytest
import scipy.integrate
from hypothesis import given, settings
from hypothesis import strategies as st

from _cli import as_command
from harvester_sim.linear import nfom_flutter
from harvester_sim.linear.closed_loop import (
    FlapFeedback,
    best_gain,
    closed_loop_flutter,
    flutter_speed_vs_gain,
    gain_bound,
    parse_gains,
)
from harvester_sim.linear.response import frequency_response, stationary_covariance, zoh
from harvester_sim.march import initial_state, integrate, integrate_batch, integrate_reference
from harvester_sim.march.kernel import HAVE_NUMBA
from harvester_sim.model import (
    BASELINE,
    Aerodynamics,
    Harvester,
    Section,
    input_matrix,
    matrices,
    nfom,
)
from harvester_sim.model.system import DELTA, FLAP_MOMENT, XI, V
from harvester_sim.model.turbulence import Dryden
from harvester_sim.reduction import nrom
from harvester_sim.studies.gust_response import gust_response
from harvester_sim.studies.turbulence import turbulent_lco

BACKENDS = ["numpy"] + (["numba"] if HAVE_NUMBA else [])
DOF = {"plunge": 0, "pitch": 1, "flap": 2}


def struct_rhs(u_star, harvester, x, u, section=Section(), aero=Aerodynamics()):
    """x' written out from doc/model.md 2.1-2.7 and the input definitions: M q'' + C q' + K q +
    f_nl + W w + kappa e_j v = E u, the lag and circuit equations with w7, w8 driven by
    w_g. Independent of the assembled A and B."""
    mats = matrices(u_star, section, aero, harvester)
    q, qd, w = x[:3], x[3:6], x[6:14]
    f_nl = np.array([0.0, section.beta_alpha * q[1] ** 3 / u_star ** 2, 0.0])
    force = -(mats.C @ qd + mats.K @ q + f_nl + mats.W @ w) + mats.E @ u
    if harvester.enabled:
        force[DOF[harvester.mounting]] -= mats.kappa * x[V]
    e = aero
    lags = [q[1] - e.eps1 * w[0], q[1] - e.eps2 * w[1], q[0] - e.eps1 * w[2], q[0] - e.eps2 * w[3],
            q[2] - e.eps1 * w[4], q[2] - e.eps2 * w[5], -e.eps3 * w[6] + u[0], -e.eps4 * w[7] + u[0]]
    out = [qd, np.linalg.solve(mats.M, force), lags]
    if harvester.enabled:
        out.append([qd[DOF[harvester.mounting]] - x[V] / (u_star * harvester.r)])
    return np.concatenate(out)


@pytest.mark.parametrize("u_star, harvester", [(7.0, Harvester()), (5.3, Harvester("pitch", 0.5, 14.7)),
                                               (8.1, Harvester("flap", 1.0, 0.3)), (6.0, BASELINE)])
def test_input_matrix_by_finite_differences(u_star, harvester):
    rng = np.random.default_rng(4)
    system = nfom(u_star, harvester=harvester)
    x = rng.normal(size=system.n) * 0.05
    u = rng.normal(size=2) * 0.01
    np.testing.assert_allclose(system.rhs(x, u), struct_rhs(u_star, harvester, x, u),
                               rtol=1e-11, atol=1e-14)
    h = 1e-3   # x' is affine in u: central differences are exact up to rounding
    fd = np.column_stack([(struct_rhs(u_star, harvester, x, u + h * e)
                           - struct_rhs(u_star, harvester, x, u - h * e)) / (2 * h) for e in np.eye(2)])
    np.testing.assert_allclose(fd, system.b, rtol=1e-8, atol=1e-13)
    np.testing.assert_array_equal(input_matrix(u_star, harvester=harvester), system.b)


def test_flap_moment_is_in_units_of_the_flap_spring():
    # in vacuo (mu -> infinity) a static hinge moment u_delta holds the flap at delta =
    # u_delta against its spring alone, at any U*, and moves nothing else
    for u_star in (2.0, 7.0, 15.0):
        system = nfom(u_star, section=Section(mu=1e12), harvester=BASELINE)
        static = -np.linalg.solve(system.a, system.b[:, FLAP_MOMENT] * 0.03)
        assert static[DELTA] == pytest.approx(0.03, rel=1e-9)
        assert np.all(np.abs(static[[XI, 1]]) < 1e-9)   # aerodynamic coupling O(1/mu)
    # only the flap row carries it, scaled by the flap stiffness (omega_delta / U*)^2
    e = matrices(7.0).E
    assert e[0, FLAP_MOMENT] == e[1, FLAP_MOMENT] == 0.0
    assert e[2, FLAP_MOMENT] == pytest.approx((3.5 / 7.0) ** 2, rel=1e-15)


@pytest.mark.parametrize("backend", BACKENDS)
def test_march_with_held_inputs_matches_the_reference(backend):
    rng = np.random.default_rng(5)
    for system in (nfom(7.0), nrom(6.8), nfom(6.5, harvester=BASELINE)):
        x0 = initial_state(system)
        u = rng.normal(size=(1000 // 8, 2)) * 0.02
        x_ref, s_ref = integrate_reference(system, x0, 1000, record_every=8, inputs=u)
        x_end, samples = integrate(system, x0, 1000, record_every=8, inputs=u, backend=backend)
        assert np.max(np.abs(samples - s_ref)) < 1e-12 and np.max(np.abs(x_end - x_ref)) < 1e-12
        # a constant input given once is the same as one row per output step
        _, held = integrate(system, x0, 1000, record_every=8, inputs=u[0], backend=backend)
        _, rows = integrate(system, x0, 1000, record_every=8, inputs=np.tile(u[0], (125, 1)),
                            backend=backend)
        assert np.array_equal(held, rows)


@settings(max_examples=40, deadline=None)
@given(every=st.integers(1, 7), chunks=st.lists(st.integers(0, 12), min_size=1, max_size=6),
       seed=st.integers(0, 1000))
def test_chunk_by_chunk_march_follows_the_input_rows(every, chunks, seed):
    # the march fed chunk by chunk (rows per output step, as a node tick feeds it) gives
    # the one-go march to rounding, each row held over exactly its output step
    system = nfom(7.0)
    rows = sum(chunks)
    u = np.random.default_rng(seed).normal(size=(rows, 2)) * 0.05
    x0 = initial_state(system)
    _, whole = integrate(system, x0, rows * every, record_every=every, inputs=u)
    x, parts, done = x0, [], 0
    for n in chunks:
        x, s = integrate(system, x, n * every, record_every=every, inputs=u[done:done + n])
        parts.append(s)
        done += n
    assert np.concatenate(parts).shape == whole.shape == (rows, 15)
    assert np.abs(np.concatenate(parts) - whole).max(initial=0.0) < 1e-13
    _, ref = integrate_reference(system, x0, rows * every, record_every=every, inputs=u)
    assert np.abs(whole - ref).max(initial=0.0) < 1e-13


def test_batch_with_inputs_and_bad_inputs():
    systems = [nfom(6.4), nfom(8.0, harvester=Harvester("pitch", 0.5, 3.0))]
    x0 = np.array([initial_state(s) for s in systems])
    u = np.random.default_rng(6).normal(size=(50, 2, 2)) * 0.01
    _, samples = integrate_batch(systems, x0, 200, record_every=4, inputs=u)
    for c, s in enumerate(systems):
        _, ref = integrate_reference(s, x0[c], 200, record_every=4, inputs=u[:, c])
        assert np.max(np.abs(samples[:, c] - ref)) < 1e-12
    with pytest.raises(ValueError, match="inputs must have shape"):
        integrate(systems[0], x0[0], 200, record_every=4, inputs=np.zeros((49, 2)))
    with pytest.raises(ValueError, match="finite"):
        integrate(systems[0], x0[0], 8, record_every=4, inputs=[[np.nan, 0.0], [0.0, 0.0]])


def test_zoh_and_frequency_response_against_closed_forms():
    a, b, dt = -0.3, 2.0, 0.7
    phi, gamma = zoh([[a]], [[b]], dt)
    assert phi[0, 0] == pytest.approx(math.exp(a * dt), rel=1e-14)
    assert gamma[0, 0] == pytest.approx((math.exp(a * dt) - 1) / a * b, rel=1e-13)
    # the sine gust's marched steady state is the frequency response (held at mid-step)
    result = gust_response(nfom(6.0), "sine", amplitude=1e-3, k=0.0845, dt=0.05)
    lin, hist = result["summary"]["linear"], result["summary"]["history"]
    assert hist["mean_power"] == pytest.approx(lin["mean_power"], rel=1e-4)
    assert hist["v"]["amplitude"] == pytest.approx(lin["v"]["amplitude"], rel=1e-4)


def test_stationary_power_in_turbulence_is_the_spectral_integral():
    # E[v^2] = int_0^inf |H_v(ik)|^2 Phi(k) dk, by quadrature, against the Lyapunov solution
    system, d = nfom(6.0), Dryden(0.01, 10.0)
    cov = stationary_covariance(system, d)
    integrand = lambda k: abs(frequency_response(system, k)[0, V]) ** 2 * d.psd(k)
    pieces = np.concatenate([[0.0], np.geomspace(1e-3, 1e3, 61)])
    var = sum(scipy.integrate.quad(integrand, lo, hi, limit=200, epsabs=0)[0]
              for lo, hi in zip(pieces[:-1], pieces[1:]))
    assert var == pytest.approx(cov[V, V], rel=1e-6)
    # and a seeded realisation agrees within its standard error
    result = gust_response(system, "dryden", dryden=d, seed=2)
    lin, hist = result["summary"]["linear"], result["summary"]["history"]
    assert abs(hist["mean_power"] - lin["mean_power"]) < 4 * hist["mean_power_stderr"]


def test_gust_response_methods_and_refusals():
    # a small step gust: the NFOM's march (what the node does) gives the linear response
    # to a fraction of a per cent in the voltage
    lin = gust_response(nfom(6.0), "step", amplitude=1e-3)["summary"]["history"]
    mar = gust_response(nfom(6.0), "step", amplitude=1e-3, method="march")["summary"]["history"]
    assert mar["peak"]["v"] == pytest.approx(lin["peak"]["v"], rel=2e-3)
    assert mar["energy"] == pytest.approx(lin["energy"], rel=4e-3)
    with pytest.raises(ValueError, match="above the flutter boundary"):
        gust_response(nfom(7.0), "step")
    with pytest.raises(ValueError, match="gust must be"):
        gust_response(nfom(6.0), "ramp")
    with pytest.raises(ValueError, match="needs the turbulence"):
        gust_response(nfom(6.0), "dryden")


def test_turbulent_lco_is_reproducible_and_calm_without_turbulence():
    system, options = nfom(7.0), dict(duration=2000.0, settle=1000.0)
    a = turbulent_lco(system, Dryden(0.01, 10.0), 5, **options)
    b = turbulent_lco(system, Dryden(0.01, 10.0), 5, **options)
    assert a["turbulent"]["mean_power"] == b["turbulent"]["mean_power"]
    assert np.array_equal(a["turbulent"]["histogram"]["counts"], b["turbulent"]["histogram"]["counts"])
    assert a["turbulent"]["histogram"]["counts"].sum() == 40000
    still = turbulent_lco(system, Dryden(0.0, 10.0), 5, **options)
    assert still["turbulent"]["mean_power"] == still["calm"]["mean_power"]
    # the calm cycle is the paper's (doc/model.md section 7: <p> = 4.4974e-4 at U* = 7), to the
    # partial cycle the fixed window includes
    assert a["calm"]["mean_power"] == pytest.approx(4.4974e-4, rel=5e-3)


# -- closed loop ---------------------------------------------------------------------

PLANT = partial(nfom, harvester=Harvester())


def test_zero_gain_is_the_open_loop():
    open_loop = nfom_flutter(Harvester())
    assert open_loop.u_star == pytest.approx(6.306942, abs=1e-6)   # tab:flutter, plunge 0.2, 1
    for law in (FlapFeedback({"alpha_dot": 0.0}), FlapFeedback({"xi": 0.0}, 50.0),
                FlapFeedback({"alpha": 0.0}, 50.0, 1.0), FlapFeedback({"alpha": 0.0}, 50.0, 0.4)):
        point = closed_loop_flutter(PLANT, law)
        assert point.u_star == pytest.approx(open_loop.u_star, abs=1e-9)
        assert point.omega == pytest.approx(open_loop.omega, abs=1e-9)


def test_sampled_loop_tends_to_the_continuous_one():
    system = PLANT(6.6)
    cont = FlapFeedback({"xi": -0.2}).spectrum(system).real.max()
    errors = []
    for rate in (1e3, 1e4, 1e5):
        for delay in (0.0, 1.0):
            g = FlapFeedback({"xi": -0.2}, rate, delay).spectrum(system).real.max()
            errors.append(abs(g - cont))
    assert errors[-1] < 1e-6 and errors[-2] < 1e-6
    assert errors[2] < errors[0] / 5 and errors[3] < errors[1] / 5   # O(T) convergence
    # the fractional delay is continuous at both ends
    g = lambda d: FlapFeedback({"alpha": -0.3}, 50.0, d).spectrum(system).real.max()
    assert g(1e-9) == pytest.approx(g(0.0), abs=1e-7)
    assert g(1.0 - 1e-9) == pytest.approx(g(1.0), abs=1e-7)


@pytest.mark.parametrize("delay", [0.0, 1.0, 0.5])
def test_delayed_loop_matrix_is_what_a_march_through_the_loop_does(delay):
    # the sampled loop run the way the node and a feedback node would run it: the NFOM
    # marched (Heun, held inputs) one sample at a time, the command computed from the
    # sample and applied ``delay`` samples later; in the linear regime its states follow
    # the powers of the closed-loop matrix, to the Heun error O(dt^2)
    law = FlapFeedback({"xi": -0.2, "alpha_dot": -1.0}, 50.0, delay)
    u_star = 7.0
    system = PLANT(u_star)
    t = law.period(u_star)                        # 1.4 tau
    k = law.row(system)
    loop = law.loop_matrix(system)
    x0 = initial_state(system, 1e-7)

    def march(m):
        dt = t / m
        switch = int(round(delay * m))
        x, u_old, out = x0.copy(), 0.0, []
        for _ in range(60):
            u_new = -k @ x
            rows = np.zeros((m, 2))
            rows[:switch, FLAP_MOMENT], rows[switch:, FLAP_MOMENT] = u_old, u_new
            x, _ = integrate(system, x, m, dt, record_every=1, inputs=rows)
            u_old = u_new
            out.append(x)
        return np.array(out)

    z = np.concatenate([x0, [0.0]]) if delay else x0
    exact = []
    for _ in range(60):
        z = loop @ z
        exact.append(z[:system.n])
    exact = np.array(exact)
    scale = np.abs(exact).max()
    coarse, fine = (np.abs(march(m) - exact).max() / scale for m in (28, 112))
    assert fine < 1e-4
    assert coarse / fine == pytest.approx(16.0, rel=0.25)     # second order: the march is Heun


def test_best_gain_and_the_bound():
    law = FlapFeedback({"xi": 0.0})
    best = best_gain(PLANT, law, "xi", -0.5, 0.0, n_scan=11, u_max=12.0)
    assert best.flutter.u_star >= np.max(best.speeds[np.isfinite(best.speeds)]) - 1e-6
    assert best.flutter.u_star > 6.9                # ~ +11 % over the open loop 6.307
    near = flutter_speed_vs_gain(PLANT, law, "xi", [best.gain - 0.01, best.gain + 0.01], u_max=12.0)
    assert np.all(near <= best.flutter.u_star + 1e-9)
    assert gain_bound(0.1, 0.05) == pytest.approx(2.0)
    unstable = closed_loop_flutter(PLANT, FlapFeedback({"alpha": -1.0}, 50.0, 1.0))
    assert unstable.unstable_at_u_min and unstable.u_star is None


@pytest.mark.parametrize("make, match", [
    (lambda: parse_gains("alpha_dot"), "STATE=GAIN"), (lambda: parse_gains("beta=1"), "unknown"),
    (lambda: parse_gains("alpha=x"), "number"), (lambda: FlapFeedback({"alpha": 1.0}, None, 1.0), "delay"),
    (lambda: FlapFeedback({"alpha": 1.0}, 50.0, 1.5), "at most one"),
    (lambda: FlapFeedback({"alpha": float("inf")}), "finite"), (lambda: FlapFeedback({}), "at least"),
    (lambda: FlapFeedback({"alpha": 1.0}, -5.0), "sample_rate"),
])
def test_closed_loop_bad_input(make, match):
    with pytest.raises(ValueError, match=match):
        make()


# -- command line ----------------------------------------------------------------------

run = as_command


def test_cli_flutter_with_flap_feedback():
    out = run("flutter", "--flap-feedback", "xi=-0.2", "--delay", "--json")
    assert out.returncode == 0, out.stderr
    payload = json.loads(out.stdout)
    assert payload["u_star_flutter"] == pytest.approx(6.306942, abs=1e-6)
    closed = payload["closed_loop"]
    assert closed["gains"] == {"xi": -0.2} and closed["sample_rate"] == 50.0 and closed["delay"] == 1.0
    assert closed["u_star_flutter"] == pytest.approx(
        closed_loop_flutter(PLANT, FlapFeedback({"xi": -0.2}, 50.0, 1.0)).u_star, abs=1e-9)
    text = run("flutter", "--flap-feedback", "alpha_dot=-5").stdout
    assert "open loop" in text and "closed loop" in text


def test_cli_gust_response_and_turbulent_lco():
    out = run("gust-response", "--u-star", "6.0", "--gust", "sine", "--k", "0.1", "--json")
    assert out.returncode == 0, out.stderr
    payload = json.loads(out.stdout)
    assert payload["gust"] == {"kind": "sine", "input": "gust", "amplitude": 0.01, "k": 0.1}
    assert {"linear", "history"} <= set(payload["summary"]) and "history" not in payload
    out = run("lco", "--u-star", "7", "--gust", "dryden", "--intensity", "0.01", "--length-scale",
              "10", "--seed", "3", "--duration", "1000", "--settle", "500", "--json")
    assert out.returncode == 0, out.stderr
    payload = json.loads(out.stdout)
    assert payload["gust"]["seed"] == 3 and len(payload["turbulent"]["histogram"]["counts"]) == 20
    assert payload["turbulent"]["mean_power"] > 0 and payload["calm"]["mean_power"] > 0


@pytest.mark.parametrize("args", [
    ["gust-response", "--u-star", "7.0"], ["gust-response", "--gust", "dryden", "--intensity", "-1"],
    ["gust-response", "--gust", "ramp"], ["flutter", "--flap-feedback", "beta=1"],
    ["flutter", "--flap-feedback", "alpha=1", "--delay", "2"],
    ["lco", "--gust", "dryden", "--length-scale", "0"], ["lco", "--gust", "dryden", "--compare"],
    ["flap-gain", "--state", "alpha"], ["flap-gain", "--state", "nope", "--k-min", "-1", "--k-max", "0"],
])
def test_cli_bad_input_one_line_exit_2(args):
    out = run(*args, "--json")
    assert out.returncode == 2, out
    assert out.stdout == "" and len(out.stderr.strip().splitlines()) == 1
    assert "Traceback" not in out.stderr
