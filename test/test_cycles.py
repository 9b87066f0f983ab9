"""Cycle measurement independent of sampling: refined crossings and peaks, the one
settled / period-two rule, and the same verdict at every sample rate.

Property tests sample closed-form signals the way the node samples a march: the first
step of a fine grid at or after each instant k / rate, at random phase, rate (>= 16
samples a cycle) and step (commensurate cases included); the answers are known exactly.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from harvester_sim.march.cycles import (
    _iterate,
    alternates,
    classify,
    cycle_peaks,
    find_cycles,
    integral,
    upward_crossings,
)
from harvester_sim.march.measure import measure_cycle, settled_cycle
from harvester_sim.model.system import ALPHA, DELTA, XI, V

PERIOD = 74.0
SETTINGS = settings(max_examples=150, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])


@st.composite
def sampling(draw):
    """Sample times as the node picks them: instants k / rate (a random rate in samples
    per cycle, >= 16), each taken at the first step of a grid of ``steps`` per sample at
    or after it (``commensurate``: the instants fall on grid points up to rounding)."""
    per_cycle = draw(st.floats(16.0, 200.0))
    steps = draw(st.integers(1, 40))
    commensurate = draw(st.booleans())
    spacing = PERIOD / (round(per_cycle) if commensurate else per_cycle)
    step = spacing / (steps if commensurate else steps + draw(st.floats(0.01, 0.99)))
    cycles = draw(st.integers(14, 20))
    instants = spacing * np.arange(1, int(cycles * PERIOD / spacing) + 1)
    t = step * np.ceil(instants / step - 1e-9)
    return np.unique(t), draw(st.floats(0.0, 2 * np.pi))


@st.composite
def shapes(draw):
    """A sinusoid with a second and a third harmonic (each up to 4 %) at random phases."""
    return [(k, draw(st.floats(0.0, 0.04)), draw(st.floats(0.0, 2 * np.pi))) for k in (2, 3)]


def periodic(theta, shape, amp=1.0):
    return amp * (np.sin(theta) + sum(a * np.sin(k * theta + p) for k, a, p in shape))


def true_extrema(shape, amp=1.0):
    theta = np.linspace(0.0, 2 * np.pi, 400001)
    y = periodic(theta, shape, amp)
    return y.max(), -y.min()


def state(t, alpha, v, xi=None, delta=None):
    x = np.zeros((t.size, 15))
    x[:, ALPHA], x[:, V] = alpha, v
    x[:, XI] = 0.0 if xi is None else xi
    x[:, DELTA] = 0.0 if delta is None else delta
    return x


CASE = dict(chi=0.2, r=1.0, mounting="plunge")


@SETTINGS
@given(sampling(), shapes(), shapes())
def test_a_sampled_periodic_signal_is_settled_at_any_rate(times, pitch_shape, v_shape):
    t, phase = times
    theta = 2 * np.pi * t / PERIOD + phase
    alpha = periodic(theta + 0.7, pitch_shape, 0.05)
    v = periodic(theta, v_shape, 0.07)
    delta = periodic(2 * theta + 0.3, [(3, 0.29, 1.0)], 0.01)    # a strong harmonic
    x = state(t, alpha, v, delta=delta)
    found = settled_cycle(t, x, **CASE)
    assert found["status"] == "settled"
    m = found["measure"]
    # the window's crossings taken from the whole series': the bits of measuring it alone
    assert m == measure_cycle(t[found["window"]], x[found["window"]], **CASE)
    assert m["period_two"] is False
    a_true = max(true_extrema(pitch_shape, 0.05))
    v_true = max(true_extrema(v_shape, 0.07))
    assert m["alpha_deg"] == pytest.approx(math.degrees(a_true), rel=1e-4)
    assert m["v"] == pytest.approx(v_true, rel=1e-4)
    assert m["period"] == pytest.approx(PERIOD, rel=1e-5)
    # chi v^2 / r averaged over whole cycles: chi/r (a1^2 + a2^2 + a3^2) amp^2 / 2
    mean_v2 = 0.5 * 0.07 ** 2 * (1 + sum(a * a for _, a, _ in v_shape))
    assert m["mean_power"] == pytest.approx(0.2 * mean_v2, rel=1e-4)


@SETTINGS
@given(sampling(), shapes())
def test_refined_crossings_and_peaks_are_far_better_than_the_samples(times, shape):
    t, phase = times
    y = periodic(2 * np.pi * t / PERIOD + phase, shape)
    crossings = upward_crossings(t, y)
    lengths = np.diff(crossings)
    assert np.all(np.abs(lengths / PERIOD - 1) < 3e-4)
    _, peaks = cycle_peaks(t, y, crossings)
    top, _ = true_extrema(shape)
    assert peaks.size >= crossings.size - 2
    assert np.all(np.abs(peaks / top - 1) < 2e-4)     # the samples alone: up to 1.9e-2 short


@SETTINGS
@given(sampling(), st.floats(0.02, 0.2), st.floats(-1.0, 1.0))
def test_a_genuine_period_two_signal_is_period_two(times, depth, offset):
    t, phase = times
    theta = 2 * np.pi * t / PERIOD + phase
    # peaks alternate 1 +- depth cos(pi/4 + offset) ... every second cycle the same
    envelope = 1.0 + depth * np.cos(0.5 * (theta - phase) + offset)
    assume(abs(math.cos(0.25 * math.pi + offset - 0.5 * phase)) > 0.2)
    alpha = 0.05 * np.sin(theta) * envelope
    v = 0.07 * np.sin(theta) * envelope
    found = settled_cycle(t, state(t, alpha, v), **CASE)
    assert found["status"] == "period-two"
    assert found["measure"]["period_two"] is True


@SETTINGS
@given(sampling(), st.floats(4e-4, 0.02))
def test_a_slowly_growing_signal_is_not_settled(times, per_cycle):
    """Growing by as little as 0.04 % a cycle (each cycle within 0.1 % of the last, which
    a successive-cycle test would pass), the last cycles span more than 0.1 %."""
    t, phase = times
    theta = 2 * np.pi * t / PERIOD + phase
    growth = np.exp(np.log1p(per_cycle) * t / PERIOD)
    found = settled_cycle(t, state(t, 0.05 * growth * np.sin(theta + 0.5),
                                   0.07 * growth * np.sin(theta)), **CASE)
    assert found["status"] == "growing"


def test_alternation_needs_a_gap_beyond_the_spread():
    assert alternates([1.0, 1.01, 1.0, 1.01, 1.0, 1.01])
    assert not alternates([1.0, 1.0005, 1.0, 1.0005])               # within 0.1 %
    assert not alternates([1.0, 1.02, 1.05, 1.07, 1.1, 1.12])       # a trend, not two levels


def test_integral_of_a_cubic_is_exact_on_irregular_samples():
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0.0, 10.0, 40))
    y = 2.0 - t + 0.5 * t ** 3
    a, b = t[2] + 0.3 * (t[3] - t[2]), t[-3] + 0.1
    exact = (2 * b - b * b / 2 + b ** 4 / 8) - (2 * a - a * a / 2 + a ** 4 / 8)
    assert integral(t, y, a, b) == pytest.approx(exact, rel=1e-12)


def test_decayed_growing_and_too_short():
    t = np.arange(1, 20001) * 0.05
    tiny = 1e-12 * np.sin(2 * np.pi * t / PERIOD)
    assert settled_cycle(t, state(t, tiny, tiny), **CASE)["status"] == "decayed"
    short = settled_cycle(t[:3000], state(t[:3000], np.sin(t[:3000]), np.sin(t[:3000])), **CASE)
    assert short["status"] == "settled"                     # 23 cycles of 2 pi
    few = t[:4000]
    one = np.sin(2 * np.pi * few / PERIOD)
    assert classify(find_cycles(few, one, one)).status == "unsettled"     # 2 cycles only


def test_the_paper_measurement_is_kept_for_every_step_records():
    """refine=False is the paper's measurement (doc/model.md section 5): largest sample, linear crossings, sample
    mean; on a record at every Heun step the two agree to the sampling error."""
    t = np.arange(1, 20001) * 0.05
    theta = 2 * np.pi * t / PERIOD
    x = state(t, 0.05 * np.sin(theta + 0.3), 0.07 * np.sin(theta), 0.1 * np.cos(theta))
    paper = measure_cycle(t, x, **CASE, refine=False)
    refined = measure_cycle(t, x, **CASE)
    samples = x[(t >= upward_crossings(t, x[:, V], refine=False)[0])]
    assert paper["v"] == np.abs(samples[:, V]).max()
    for key in ("alpha_deg", "xi", "v", "period"):
        assert paper[key] == pytest.approx(refined[key], rel=2e-5), key
    # the sample mean differs by the window-end term, O(1 / samples)
    assert paper["mean_power"] == pytest.approx(refined["mean_power"], rel=1e-4)
    assert refined["v"] == pytest.approx(0.07, rel=1e-9)


# -- the march, sampled as the node samples it -------------------------------------------
RATES = (20.0, 37.0, 50.0, 200.0, 1000.0)


def node_samples(sim_time, rate):
    """Index of the first step at or after each instant k / rate (the node's rule)."""
    instants = np.arange(1, int(sim_time[-1] * rate) + 1) / rate
    i = np.unique(np.searchsorted(sim_time, instants - 1e-12))
    return i[i < sim_time.size]


@pytest.fixture(scope="module")
def both_at_7_5():
    """LiveMarch, model both at U* = 7.5 (reproject), 5000 tau from rest at every step."""
    from harvester_sim.live.march import LiveMarch
    from harvester_sim.live.parameters import defaults
    live = LiveMarch({**defaults(), "model": "both", "u_star": 7.5, "treatment": "reproject"})
    chunk = live.advance(100000)
    return live, chunk


def test_verdict_and_tab_romfom_errors_are_the_same_at_every_rate(both_at_7_5):
    from harvester_sim.logs.compare import settle
    from harvester_sim.paper_values import Printed, load

    live, chunk = both_at_7_5
    (row,) = [r for r in load()["tab:romfom"]["rows"] if r["u_star"] == "7.50"]
    keys = {"alpha": "alpha_deg", "xi": "xi", "delta": "delta_deg", "v": "v",
            "mean_power": "mean_power"}
    for rate in RATES:
        i = node_samples(chunk.sim_time, rate)
        measured = {}
        for model in ("nfom", "nrom"):
            status, window, m = settle(chunk.tau[i], chunk.full[model][i], **CASE)
            assert status == "settled", (rate, model, status)
            measured[model] = m
        for q, key in keys.items():
            error = 100 * (measured["nrom"][key] / measured["nfom"][key] - 1)
            printed = Printed(row["reproject"][q]).value
            assert abs(error - printed) <= 0.05, (rate, q, error, printed)


def test_the_live_estimate_and_the_log_comparison_agree(both_at_7_5):
    """The node's lco estimate (its own history) and compare (on the published samples)
    apply the same rule: the same status, the same cycle to 1e-4."""
    from harvester_sim.live.march import HISTORY_TAU
    from harvester_sim.logs.compare import settle

    live, chunk = both_at_7_5
    for model in ("nfom", "nrom"):
        estimate = live.lco(model)
        assert estimate["status"] == "settled" and estimate["settled"]
        for rate in (20.0, 50.0):
            i = node_samples(chunk.sim_time, rate)
            status, _, m = settle(chunk.tau[i], chunk.full[model][i], **CASE)
            assert status == "settled"
            for key in ("alpha_deg", "xi", "delta_deg", "v", "mean_power", "period"):
                assert m[key] == pytest.approx(estimate[key], rel=1e-4), (model, rate, key)
        # and on exactly the samples the estimate used, exactly the same answer
        t, x = live._history.tau, live._history.full(model)
        keep = t >= live.tau - HISTORY_TAU
        status, _, m = settle(t[keep], x[keep], **CASE)
        assert status == estimate["status"]
        assert all(m[k] == estimate[k] for k in ("alpha_deg", "v", "period", "mean_power"))



@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.lists(st.floats(1e-6, 1e6), min_size=1, max_size=8), st.integers(0, 15))
def test_newton_cut_short_gives_the_bits_of_every_iteration(values, count):
    # Heron's iteration for sqrt ends on a float or alternates between two neighbours
    a = np.array(values)
    update = lambda s: 0.5 * (s + a / s)          # noqa: E731
    full = a.copy()
    for _ in range(count):
        full = update(full)
    assert np.array_equal(_iterate(update, a.copy(), count), full)
