"""The node's piece sizing (``live.pacing.PieceCost``): learnt from the pieces it marches.

A piece of n steps costs an overhead plus n times a cost per step, plus the samples it
publishes; the estimate must never make a piece dearer than the tick's budget (plus one
overhead), and must follow a change of cost.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harvester_sim.live.pacing import PieceCost

BUDGET = 0.005


def learn(overhead, per_step, sizes, sample_cost=0.0, samples_every=0, noise=0.0, seed=0):
    """A PieceCost fed pieces of ``sizes`` steps; also the true mean cost per step."""
    rng = np.random.default_rng(seed)
    cost = PieceCost()
    done = 0
    for n in sizes:
        samples = (done + n) // samples_every - done // samples_every if samples_every else 0
        done += n
        cost.update(n, (overhead + per_step * n + sample_cost * samples)
                    * (1 + noise * rng.uniform(-1, 1)))
    return cost, per_step + (sample_cost / samples_every if samples_every else 0.0)


@settings(max_examples=300, deadline=None)
@given(st.floats(2e-5, 5e-4), st.floats(1e-7, 1e-4), st.integers(1, 3000), st.booleans(),
       st.floats(0.0, 3e-4), st.integers(0, 60), st.floats(0.0, 0.3), st.integers(0, 99))
def test_a_piece_sized_for_the_budget_never_costs_more(overhead, per_step, size, jitter,
                                                        sample_cost, samples_every, noise,
                                                        seed):
    rng = np.random.default_rng(seed)
    sizes = rng.integers(size, 3 * size + 1, 300) if jitter else [size] * 300
    cost, mean_per_step = learn(overhead, per_step, sizes, sample_cost, samples_every,
                                noise, seed)
    n = cost.steps_within(BUDGET)
    true = overhead + mean_per_step * n
    assert true <= (BUDGET + overhead) * (1 + noise) / (1 - noise) or n == 1, (n, true)
    if overhead < 0.01 * mean_per_step * size:        # long pieces: the overhead is small
        assert true >= 0.5 * BUDGET * (1 - noise) / (1 + noise) or n == 1, (n, true)


def test_the_defaults_at_real_time():
    """About the node at the defaults: 7 steps a tick, 90 us a piece, 0.3 us a step, a
    sample (150 us) every 28 steps: the piece for a whole budget has some 270 steps, a
    delay of 0.19 s of simulated time caught up at once."""
    cost, _ = learn(9e-5, 3e-7, [7] * 2000, sample_cost=1.5e-4, samples_every=28, noise=0.2)
    assert 230 < cost.steps_within(BUDGET) < 310


def test_the_estimate_follows_a_change_of_cost():
    cost, _ = learn(1e-4, 1e-6, [2000] * 100)
    cheap = cost.steps_within(BUDGET)
    for _ in range(200):                      # e.g. 1000 samples/s: 20 x the cost per step
        cost.update(2000, 1e-4 + 2e-5 * 2000)
    assert cost.steps_within(BUDGET) < cheap / 10
    assert cost.steps_within(BUDGET) == pytest.approx(BUDGET / (2e-5 + 1e-4 / 2000), rel=0.03)


def test_one_slow_piece_does_not_shrink_the_next_ones():
    cost, _ = learn(9e-5, 3e-7, [7] * 500, sample_cost=1.5e-4, samples_every=28)
    before = cost.steps_within(BUDGET)
    cost.update(7, 0.05)                          # e.g. a garbage collection: 50 ms
    assert cost.steps_within(BUDGET) > 0.9 * before
    fresh = PieceCost()
    fresh.update(7, 2e-3)                         # the first piece of a run, cold
    assert fresh.steps_within(BUDGET) > 0.7 * PieceCost().steps_within(BUDGET)


def test_nothing_learnt_from_empty_or_bad_pieces():
    cost = PieceCost()
    before = cost.per_step
    for steps, seconds in ((0, 1.0), (5, float("nan")), (5, -1.0)):
        cost.update(steps, seconds)
    assert cost.per_step == before and cost.steps_within(0.0) == 1
