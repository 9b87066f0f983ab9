"""The flap damper's law without ROS: the command arithmetic (property tests over random
gains, bounds and samples), reading y from the harvester's own joint_states builder, the
refusals, and the offline loop (harvester_sim.control.flap_law.march_loop) against the
library's linear closed-loop analysis and an independent static-equilibrium solve."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from harvester_sim.control.flap_law import (
    FEEDBACK_STATES,
    MAX_FLAP_MOMENT,
    MAX_GAIN,
    FlapLaw,
    march_loop,
)
from harvester_sim.linear.closed_loop import FlapFeedback, closed_loop_flutter
from harvester_sim.march import initial_state, integrate
from harvester_sim.model import nfom
from harvester_sim.model.system import FLAP_MOMENT, FULL_STATE_NAMES

finite = st.floats(-1e6, 1e6, allow_nan=False)
gains = st.floats(-MAX_GAIN, MAX_GAIN, allow_nan=False)
bounds = st.floats(1e-6, MAX_FLAP_MOMENT)
states = st.sampled_from(sorted(FEEDBACK_STATES))
K_BEST = -0.2666            # the node's default gain on xi


@given(states, gains, bounds, finite)
def test_the_command_is_minus_k_y_within_the_bound(state, gain, bound, y):
    u, clamped = FlapLaw(state, gain, bound).command(y)
    assert abs(u) <= bound
    assert clamped == (abs(gain * y) > bound)
    if clamped:
        assert u == math.copysign(bound, -gain * y)
    else:
        assert u == -gain * y
    assert math.copysign(1.0, u) == math.copysign(1.0, u + 0.0)    # never -0.0


@pytest.mark.parametrize("y", [math.nan, math.inf, -math.inf])
def test_a_sample_that_is_not_finite_is_refused(y):
    with pytest.raises(ValueError, match="not finite"):
        FlapLaw("alpha", 1.0).command(y)


@pytest.mark.parametrize("kwargs, words", [
    ({"state": "v", "gain": 1.0}, "state must be one of"),
    ({"state": "alpha_dot", "gain": math.nan}, "gain must be a number"),
    ({"state": "alpha_dot", "gain": 1001.0}, "gain must be a number in [-1000, 1000]"),
    ({"state": "alpha_dot", "gain": True}, "gain must be a number"),
    ({"state": "xi", "gain": 1.0, "max_flap_moment": 0.0}, "max_flap_moment must be > 0"),
    ({"state": "xi", "gain": 1.0, "max_flap_moment": 11.0}, "max_flap_moment must be"),
    ({"state": "xi", "gain": 1.0, "max_flap_moment": -0.1}, "max_flap_moment must be"),
])
def test_bad_laws_are_refused_with_the_reason(kwargs, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        FlapLaw(**kwargs)


@given(st.lists(finite, min_size=15, max_size=15), states)
def test_y_is_read_from_the_harvesters_joint_states(x_full, state):
    """The sim node's own message builder, read back by name: the state of that name."""
    messages = pytest.importorskip("harvester_sim.ros.messages")
    msg = messages.joint_states(np.array(x_full), 1.25)
    y = FlapLaw(state, 1.0).read(msg.name, msg.position, msg.velocity)
    assert y == x_full[FULL_STATE_NAMES.index(state)]


def test_a_sample_without_the_joint_or_its_field_is_refused():
    law = FlapLaw("alpha_dot", 1.0)
    with pytest.raises(ValueError, match="no joint 'pitch'"):
        law.read(["plunge", "flap"], [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="no velocity for 'pitch'"):
        law.read(["plunge", "pitch", "flap"], [0.0, 0.1, 0.0], [0.0])
    assert law.read(["pitch"], [0.5], [0.25]) == 0.25        # any order, any subset


# -- the offline loop ------------------------------------------------------------------

def test_the_open_loop_is_the_plain_march():
    system = nfom(7.0)
    history = march_loop(system, None, 100.0)
    x_end, samples = integrate(system, initial_state(system), 2000, 0.05, 28)
    assert np.array_equal(history.x[1:], samples) and np.array_equal(history.x[0],
                                                                     initial_state(system))
    assert np.allclose(history.tau, 1.4 * np.arange(len(history.tau)), rtol=0, atol=1e-9)


def test_each_command_is_held_from_its_delay_until_the_next():
    """Replayed by plain marches: the command from sample k (step 26 k) is held over the
    steps from 26 k + 13 to 26 (k + 1) + 13 (half a sample of delay)."""
    system = nfom(6.5)                         # 26 steps a sample at 50/s
    law = FlapLaw("alpha", -0.3)
    history = march_loop(system, law, 26 * 0.05 * 6, delay=0.5)
    x = initial_state(system)
    row = np.zeros(system.inputs)
    for k in range(6):                         # replay: 13 steps on the old, 13 on the new
        x, _ = integrate(system, x, 13, 0.05, 13, inputs=row)
        row[FLAP_MOMENT] = history.u[k]
        x, _ = integrate(system, x, 13, 0.05, 13, inputs=row)
        assert np.array_equal(x, history.x[k + 1])
        assert history.u[k + 1] == 0.3 * x[FULL_STATE_NAMES.index("alpha")]


@pytest.mark.parametrize("delay", [1.0, 0.5, 0.0])
def test_small_motions_decay_at_the_rate_of_the_linear_closed_loop(delay):
    """The nonlinear, Heun-marched loop at small amplitude against the exact discretisation
    of the linear loop (closed_loop.FlapFeedback, same rate and delay): 26 steps a sample
    at U* = 6.5, so the delay is a whole number of steps."""
    system = nfom(6.5)
    history = march_loop(system, FlapLaw("xi", K_BEST), 3000.0, delay=delay)
    spectrum = FlapFeedback({"xi": K_BEST}, 50.0, delay).spectrum(system)
    slowest = spectrum[np.argmax(spectrum.real)]
    assert abs(slowest.imag) > 0.05                    # the pitch-plunge mode
    starts = np.arange(1000.0, 2800.0, 200.0)
    amplitudes = [history.amplitude("alpha", t, t + 200.0) for t in starts]
    rate = np.polyfit(starts, np.log(amplitudes), 1)[0]
    assert rate == pytest.approx(slowest.real, rel=0.02)


def static_equilibrium(system, law, guess):
    """x with rhs(x, u(x)) = 0, u = -K y: Newton on the nonlinear static equations."""
    b = system.b[:, FLAP_MOMENT]
    k = np.zeros(system.n)
    k[FULL_STATE_NAMES.index(law.state)] = law.gain
    x = np.array(guess, dtype=float)
    for _ in range(50):
        u = np.zeros(system.inputs)
        u[FLAP_MOMENT] = -k @ x
        residual = system.rhs(x, u)
        if np.abs(residual).max() < 1e-14:
            return x
        x = x - np.linalg.solve(system.jacobian(x) - np.outer(b, k), residual)
    raise AssertionError(f"Newton did not converge: residual {np.abs(residual).max():.3g}")


def test_beyond_the_divergence_speed_the_loop_settles_on_the_static_deflection():
    """Past the closed-loop boundary of the default law (a real root: divergence) the cubic
    pitch spring holds a deflected equilibrium, the root of the static equations."""
    law = FlapLaw("xi", K_BEST)
    boundary = closed_loop_flutter(nfom, FlapFeedback({"xi": K_BEST}, 50.0, 1.0), 6.0, 8.0)
    assert boundary.omega < 1e-9
    system = nfom(boundary.u_star + 0.1)
    history = march_loop(system, law, 4000.0, delay=1.0)
    end = history.x[-1]
    solved = static_equilibrium(system, law, 1.3 * end)     # from 30 % off
    assert np.abs(solved).max() > 1e-2                       # not the origin
    # to what 4000 tau of a slow real mode leave (the velocities are still 1e-10)
    assert np.abs(end - solved).max() < 1e-7 * np.abs(solved).max()
    assert abs(history.u[-1]) < law.max_flap_moment          # not held by the clamp
