"""One command input of the node (live.commands.Command), ROS-free: property tests over
arbitrary command streams."""
from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from harvester_sim.live.commands import Command

values = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([0.1, -0.1, 0.0, -0.0, math.nan, math.inf]))


@given(stream=st.lists(st.tuples(values, st.floats(0.0, 0.2)), max_size=60),
       limit=st.sampled_from([0.0, 0.05, 0.1, 10.0]), timeout=st.sampled_from([0.0, 0.1, 0.5]))
def test_a_command_stream(stream, limit, timeout):
    """Held values are finite and within the limit; refused ones change nothing; the
    counts add up; a silence longer than the timeout returns the value to 0 once."""
    command = Command("gust", limit, timeout)
    now, held, last_valid = 0.0, 0.0, None
    for value, wait in stream:
        now += wait
        timed_out = command.expire(now)
        if timed_out:
            assert timeout > 0 and now - last_valid > timeout
            held = 0.0
        assert command.value == held
        taken = command.receive(value, now)
        assert taken == math.isfinite(value)
        if taken:
            held, last_valid = max(-limit, min(limit, value)), now
            assert not command.timed_out
        assert command.value == held and abs(command.value) <= limit
    finite = sum(math.isfinite(v) for v, _ in stream)
    assert command.received == finite and command.refused == len(stream) - finite
    assert command.clamped == sum(math.isfinite(v) and abs(v) > limit for v, _ in stream)


def test_the_timeout_fires_once_and_clears_on_the_next_command():
    command = Command("flap_moment", 0.1, 0.5)
    assert not command.expire(10.0)                 # never commanded: nothing to time out
    command.receive(0.05, 0.0)
    assert not command.expire(0.5) and command.value == 0.05
    assert command.expire(0.51) and command.value == 0.0 and command.timed_out
    assert not command.expire(5.0) and command.timeouts == 1
    command.receive(math.nan, 6.0)                  # a refused command does not clear it
    assert command.timed_out
    command.receive(0.02, 6.1)
    assert not command.timed_out and command.value == 0.02


def test_a_lower_limit_clamps_the_held_value_uncounted():
    command = Command("gust", 0.1, 0.0)
    command.receive(0.08, 0.0)
    command.set_limits(0.05, 0.0)
    assert command.value == 0.05 and command.clamped == 0
    assert not command.expire(1e9)                  # timeout 0: held for ever
