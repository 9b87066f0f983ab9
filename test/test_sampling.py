"""Sample selection of the node (``harvester_sim.live.sampling``): property tests.

The march's time is modelled exactly as ``LiveMarch`` computes it (segments of constant
step length, step j at start + step * j); chunks of 1 to 1e5 steps, U* changes between
chunks, pauses, resets and sample-rate changes. The reference for "the first step at or
after each instant" is a plain search over every step time of the run.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from harvester_sim.live.march import LiveMarch
from harvester_sim.live.parameters import defaults
from harvester_sim.live.sampling import TOLERANCE, Sampler

DEFAULTS = {"dt": 0.05, "u_star": 7.0, "omega_alpha": 10.0, "rate": 50.0}
"""config/harvester_sim.yaml: one sample every 28 steps exactly."""


class Timeline:
    """Step times as LiveMarch computes them, offered to a Sampler chunk by chunk."""

    def __init__(self, step: float, rate: float):
        self.start, self.step, self.j = 0.0, step, 0
        self.times = [np.array([0.0])]          # every step time of the run, in order
        self.tols = [np.array([TOLERANCE * step])]
        self.samples: list[float] = []
        self.sampler = Sampler(rate, 0.0)
        self.instants = []                       # (anchor, rate, first k, last k) per rate
        self.offer(self.start, self.step, 0, 1)  # instant 0: the initial state

    @property
    def now(self) -> float:
        return self.start + self.step * self.j

    def offer(self, start, step, first, count):
        raw = self.sampler.select(start, step, first, count)
        assert all(type(c) is int for c in raw)
        chosen = np.array(raw, dtype=int)
        self.reach_tol = TOLERANCE * step
        assert np.all((chosen >= 0) & (chosen < count))
        assert np.all(np.diff(chosen) > 0)
        self.samples.extend(start + step * (first + chosen))

    def advance(self, n: int) -> None:
        j = self.j + np.arange(1, n + 1)
        self.times.append(self.start + self.step * j)
        self.tols.append(np.full(n, TOLERANCE * self.step))
        self.offer(self.start, self.step, self.j + 1, n)
        self.j += n

    def new_step(self, step: float) -> None:          # a U*, dt or omega_alpha change
        if step != self.step:
            self.start, self.step, self.j = self.now, step, 0

    def new_rate(self, rate: float) -> None:          # a sample_rate change
        self.close_rate()
        self.sampler.restart(rate, self.now)
        self.offer(self.start, self.step, self.j, 1)  # the current step is instant 0

    def close_rate(self) -> None:
        s = self.sampler
        self.instants.append((s.anchor, s.rate, s.taken, self.now, self.reach_tol))

    def check(self) -> None:
        """The invariants, against a search over every step of the run."""
        self.close_rate()
        times, tols = np.concatenate(self.times), np.concatenate(self.tols)
        samples = np.array(self.samples)
        assert np.all(np.diff(samples) > 0), "sample times strictly increase"
        reach = times + tols                  # a step this close before an instant is at it
        expected = set()
        for anchor, rate, taken, end, tol in self.instants:
            # every instant up to the end was taken, and no later one: floor(T rate) + 1
            # (one more if an instant lies within the tolerance after the last step)
            assert taken in (math.floor((end - anchor) * rate) + 1,
                             math.floor((end - anchor + tol) * rate) + 1)
            k = np.arange(taken)
            first = np.searchsorted(reach, anchor + k / rate, side="left")
            assert np.all(first < times.size)
            expected.update(times[first].tolist())
        # each instant gets exactly one sample, the first step at or after it, and every
        # published step is the sample of an instant (a step shared by several instants,
        # or already published before a rate change, is published once)
        assert set(samples.tolist()) == expected


def step_of(dt, u_star, omega_alpha):
    return dt / (u_star * omega_alpha)


exact_dt = st.sampled_from([0.05, 0.025, 0.01, 0.1, 0.5, 0.001, 0.2])
exact_u = st.sampled_from([7.0, 5.0, 10.0, 1.0, 20.0, 7.5, 6.25])
exact_omega = st.sampled_from([10.0, 1.0, 50.0, 100.0, 20.0, 0.5])
exact_rate = st.sampled_from([50.0, 70.0, 100.0, 1000.0, 1.0, 0.5, 200.0, 20.0, 37.0])
dts = st.one_of(exact_dt, st.floats(1e-3, 0.5))
u_stars = st.one_of(exact_u, st.floats(1.0, 20.0))
omegas = st.one_of(exact_omega, st.floats(0.01, 1e4))
rates = st.one_of(exact_rate, st.floats(0.1, 1000.0))
chunk_sizes = st.one_of(st.integers(1, 30), st.integers(1, 2000), st.integers(1, 100_000))
operations = st.lists(st.one_of(
    st.tuples(st.just("advance"), chunk_sizes),
    st.tuples(st.just("u_star"), u_stars),
    st.tuples(st.just("rate"), rates),
    st.tuples(st.just("pause"), st.integers(0, 0)),      # time stops: nothing is offered
    st.tuples(st.just("reset"), st.integers(0, 0))),     # the state jumps, time runs on
    min_size=1, max_size=25)


def run(dt, u_star, omega_alpha, rate, ops, budget=400_000):
    line = Timeline(step_of(dt, u_star, omega_alpha), rate)
    for op, value in ops:
        if op == "advance":
            n = min(value, budget)
            budget -= n
            if n:
                line.advance(n)
        elif op == "u_star":
            line.new_step(step_of(dt, value, omega_alpha))
        elif op == "rate":
            line.new_rate(value)
    line.check()
    return line


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(dts, u_stars, omegas, rates, operations)
def test_every_instant_once_at_the_first_step_at_or_after_it(dt, u_star, omega_alpha, rate, ops):
    run(dt, u_star, omega_alpha, rate, ops)


@settings(max_examples=200, deadline=None)
@given(exact_dt, exact_u, exact_omega, st.integers(1, 200),
       st.lists(chunk_sizes, min_size=1, max_size=20))
def test_commensurate_rates_sample_every_m_steps(dt, u_star, omega_alpha, m, chunks):
    """rate = 1 / (m steps): the samples are exactly m steps apart, whatever the chunks."""
    step = step_of(dt, u_star, omega_alpha)
    rate = 1.0 / (m * step)
    assume(0.1 <= rate <= 1000.0)
    line = run(dt, u_star, omega_alpha, rate, [("advance", n) for n in chunks])
    j = np.rint(np.array(line.samples) / step).astype(int)
    assert np.all(np.diff(j) == m), np.unique(np.diff(j))
    assert line.sampler.taken == j.size == math.floor(line.now * rate + 1e-9) + 1


def test_the_defaults_with_the_node_s_chunks_for_an_hour():
    """The configuration that crashed the node: 28 steps a sample, 10-20 steps a tick."""
    rng = np.random.default_rng(12)
    step = step_of(DEFAULTS["dt"], DEFAULTS["u_star"], DEFAULTS["omega_alpha"])
    sampler = Sampler(DEFAULTS["rate"], 0.0)
    got = [0] if sampler.select(0.0, step, 0, 1) else []
    j = 0
    while j < 3600 * 1400:
        n = int(rng.integers(10, 21))
        chosen = np.array(sampler.select(0.0, step, j + 1, n), dtype=int)
        assert np.all((chosen >= 0) & (chosen < n))
        got.extend(j + 1 + chosen)
        j += n
    assert np.all(np.diff(got) == 28)
    assert len(got) == sampler.taken == math.floor(j * step * DEFAULTS["rate"] + 1e-9) + 1


def test_the_defaults_in_the_live_march_for_five_minutes():
    """The same through LiveMarch itself, as the node ticks at real time (14 steps)."""
    rng = np.random.default_rng(3)
    live = LiveMarch({**defaults(), "log_path": ""})
    sampler = Sampler(DEFAULTS["rate"], 0.0)
    now = live.current()
    times = list(now.sim_time[sampler.select(now.segment_start, now.step_seconds, now.first, 1)])
    while live.sim_time < 300.0:
        chunk = live.advance(int(rng.integers(10, 21)))
        chosen = np.array(sampler.select(chunk.segment_start, chunk.step_seconds, chunk.first,
                                         len(chunk)), dtype=int)
        assert np.all((chosen >= 0) & (chosen < len(chunk)))
        times.extend(chunk.sim_time[chosen])
    j = np.rint(np.array(times) / live.step_seconds).astype(int)
    assert np.all(np.diff(j) == 28)
    assert len(times) == math.floor(live.sim_time * DEFAULTS["rate"] + 1e-9) + 1


def test_a_rate_above_the_step_rate_publishes_every_step_once():
    step = step_of(0.5, 1.0, 0.01)                  # 50 s a step, 1000 instants a second
    sampler = Sampler(1000.0, 0.0)
    assert sampler.select(0.0, step, 0, 1) == [0]
    assert sampler.select(0.0, step, 1, 5) == [0, 1, 2, 3, 4]
    assert sampler.taken == 5 * 50 * 1000 + 1


def test_bad_rates_are_refused():
    for rate in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="rate"):
            Sampler(rate, 0.0)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(
    st.tuples(st.just("advance"), st.one_of(st.integers(1, 40), st.integers(1, 3000))),
    st.tuples(st.just("u_star"), st.one_of(st.just(7.0), st.floats(6.5, 8.0))),
    st.tuples(st.just("rate"), st.one_of(exact_rate, st.floats(0.1, 1000.0))),
    st.tuples(st.just("reset"), st.just(0))), min_size=1, max_size=15))
def test_the_live_march_offers_its_steps_on_the_integer_grid(ops):
    """LiveMarch's chunks, current state and segments, fed to a Sampler as the node does."""
    live = LiveMarch({**defaults(), "log_path": ""})
    line = Timeline(live.step_seconds, 50.0)
    for op, value in ops:
        if op == "advance":
            chunk = live.advance(value)
            assert chunk.step_seconds == live.step_seconds == line.step
            np.testing.assert_array_equal(
                chunk.sim_time, chunk.segment_start + chunk.step_seconds
                * (chunk.first + np.arange(len(chunk))))
            line.advance(value)
            np.testing.assert_array_equal(chunk.sim_time, line.times[-1])
        elif op == "u_star":
            live.apply(*live.candidate({"u_star": value}))
            line.new_step(live.step_seconds)
        elif op == "rate":
            line.new_rate(value)
        else:
            live.reset()
        now = live.current()
        assert now.sim_time[0] == live.sim_time == line.now and now.first == line.j
        np.testing.assert_array_equal(now.reduced["nfom"][0], live.states["nfom"])
    line.check()


@settings(max_examples=200, deadline=None)
@given(calls=st.lists(st.tuples(st.integers(1, 1000), st.sampled_from(
    [1e-4, 0.0017857142857142857, 0.01, 0.05]), st.booleans()), min_size=1, max_size=12),
       rate=st.sampled_from([0.7, 50.0, 333.0, 2000.0, 30000.0]),
       anchor=st.floats(-1.0, 1.0))
def test_many_instants_at_once_select_what_the_loop_selects(calls, rate, anchor):
    """From MANY instants on select works in arrays; it selects the steps, and leaves the
    sampler in the state, that the loop over the instants does (the loop alone: MANY
    out of reach), with several instants per step, new segments and new rates."""
    import harvester_sim.live.sampling as sampling
    runs = []
    for many in (sampling.MANY, math.inf):
        sampler, start, j, out = Sampler(rate, anchor), 0.0, 0, []
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr(sampling, "MANY", many)
            for count, step, restart in calls:
                if restart:
                    start, j = start + step * j, 0
                    sampler.restart(rate * 1.5, start)
                out.append((sampler.select(start, step, j + 1, count),
                            sampler.taken, sampler.last))
                j += count
        runs.append(out)
    assert runs[0] == runs[1]
