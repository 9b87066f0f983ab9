"""Wall clock to owed simulated time, without drift.

The target is computed from an anchor, never accumulated tick by tick:
sim_target(now) = sim_anchor + rate (now - wall_anchor). The node marches the whole
number of steps that brings its simulated time to within one step of the target, so
after N wall seconds the simulated time is N x rate within one step, however the ticks
jitter. The anchor moves only when the rate changes or the march pauses.
"""
from __future__ import annotations

import math


class Pacer:
    """Owed steps for a march at ``rate`` simulated seconds per wall second (0 = unpaced)."""

    def __init__(self, rate: float, wall_now: float, sim_now: float):
        self.rebase(wall_now, sim_now, rate)

    def rebase(self, wall_now: float, sim_now: float, rate: float | None = None) -> None:
        """Restart the mapping at (wall_now, sim_now), optionally with a new rate."""
        if rate is not None:
            self.rate = float(rate)
        self.wall_anchor = float(wall_now)
        self.sim_anchor = float(sim_now)

    @property
    def unpaced(self) -> bool:
        return self.rate == 0.0

    def target(self, wall_now: float) -> float:
        """Simulated time owed at ``wall_now`` (inf when unpaced)."""
        if self.unpaced:
            return math.inf
        return self.sim_anchor + self.rate * (wall_now - self.wall_anchor)

    def owed_steps(self, wall_now: float, sim_now: float, step_seconds: float) -> int:
        """Whole steps of ``step_seconds`` that keep sim_now at or just below the target."""
        if self.unpaced:
            raise ValueError("an unpaced march owes no fixed number of steps")
        # the tiny slack keeps a step that lands exactly on the target from slipping a tick
        return max(0, math.floor((self.target(wall_now) - sim_now) / step_seconds + 1e-9))
