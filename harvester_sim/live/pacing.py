"""Wall clock to owed simulated time, without drift; what a piece of the march costs.

The target is computed from an anchor, never accumulated tick by tick:
sim_target(now) = sim_anchor + rate (now - wall_anchor). The node marches the whole
number of steps that brings its simulated time to within one step of the target, so
after N wall seconds the simulated time is N x rate within one step, however the ticks
jitter. The anchor moves only when the rate changes or the march pauses. ``PieceCost``
sizes the pieces a tick marches in, so that a tick's work stays within its budget.
"""
from __future__ import annotations

import math


class Pacer:
    """Owed steps for a march at ``rate`` simulated seconds per wall second (0: ``unpaced``,
    as fast as possible)."""

    def __init__(self, rate: float, wall_now: float, sim_now: float):
        self.rebase(wall_now, sim_now, rate)

    def rebase(self, wall_now: float, sim_now: float, rate: float | None = None) -> None:
        """Restart the mapping at (wall_now, sim_now), optionally with a new rate."""
        if rate is not None:
            self.rate = float(rate)
            self.unpaced = self.rate == 0.0
        self.wall_anchor = float(wall_now)
        self.sim_anchor = float(sim_now)

    def target(self, wall_now: float) -> float:
        """Simulated time owed at ``wall_now`` (inf when unpaced)."""
        if self.unpaced:
            return math.inf
        return self.sim_anchor + self.rate * (wall_now - self.wall_anchor)

    def wall_time(self, sim_time: float) -> float:
        """Wall time at which ``sim_time`` is owed (the inverse of :meth:`target`)."""
        if self.unpaced:
            raise ValueError("an unpaced march owes no simulated time at a fixed wall time")
        return self.wall_anchor + (sim_time - self.sim_anchor) / self.rate

    def owed_steps(self, wall_now: float, sim_now: float, step_seconds: float) -> int:
        """Whole steps of ``step_seconds`` that keep sim_now at or just below the target."""
        if self.unpaced:
            raise ValueError("an unpaced march owes no fixed number of steps")
        # the tiny slack keeps a step that lands exactly on the target from slipping a tick
        return max(0, math.floor((self.target(wall_now) - sim_now) / step_seconds + 1e-9))


def next_on_grid(due: float, now: float, period: float) -> float:
    """The first instant after ``now`` of the grid ``due + k period`` (k >= 1): what is
    done at a wall-clock rate keeps its grid, the instants missed while behind skipped.

    >>> next_on_grid(1.0, 1.01, 0.5), next_on_grid(1.0, 2.2, 0.5)
    (1.5, 2.5)
    """
    return due + period * (math.floor((now - due) / period) + 1)


class PieceCost:
    """What a step of the march costs (seconds, publishing included: of the thread's CPU
    at real time, of the wall clock as fast as possible), learnt from the pieces marched:
    the ratio of the costs to the steps, each sum decaying by DECAY per piece, so that the
    last few dozen pieces count.

    The ratio of sums, not a mean of per-piece rates: a piece that publishes no sample is
    cheap, the next one dear, and the mean of their rates overstates what a long piece
    achieves. The per-piece overhead is counted as if it were per step, so the estimate
    is on the safe side: a piece sized for ``seconds`` costs at most ``seconds`` plus one
    overhead; at real time (a few steps a piece) it is smaller than it could be. A piece
    counts at most OUTLIER times its expected cost, so that one slow piece (a first call,
    a garbage collection) does not shrink the next ones; a lasting change of cost is
    followed within a few dozen pieces.
    """

    DECAY = 0.98
    OUTLIER = 4.0
    PRIOR_STEPS = 100.0         # the initial guess counts as this many steps

    def __init__(self, per_step: float = 5e-5):
        self._seconds, self._steps = float(per_step) * self.PRIOR_STEPS, self.PRIOR_STEPS

    @property
    def per_step(self) -> float:
        """Seconds per step, as learnt so far."""
        return self._seconds / self._steps

    def update(self, steps: int, seconds: float) -> None:
        """Account for a piece of ``steps`` steps that took ``seconds``."""
        if steps <= 0 or not seconds >= 0:
            return
        seconds = min(seconds, self.OUTLIER * self.per_step * steps)
        self._seconds = self.DECAY * self._seconds + seconds
        self._steps = self.DECAY * self._steps + steps

    def steps_within(self, seconds: float) -> int:
        """The most steps a piece can have to cost about ``seconds`` (at least 1)."""
        return max(1, int(seconds / self.per_step))
