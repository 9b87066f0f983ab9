"""Which marched steps the node publishes: the first step at or after each sample instant.

ROS-free. The instants are s_k = anchor + k / rate, k = 0, 1, 2, ... (simulated seconds).
The march's time is piecewise uniform: within a *segment* of constant step length h
(constant U*, dtau, omega_alpha) step j lies at t_j = start + j h, j an integer. Sampling
works on those integers: with

    K(j) = floor((start - anchor + (j + TOLERANCE) h) rate) + 1,

the number of instants at or before step j, step j is the sample of every instant k with
K(j - 1) <= k < K(j), so it is published when K(j) > K(j - 1). K is evaluated only at the
steps being offered and never decreases in j (every operation in it is monotone), so

* a selected position is one of the offered steps (in range by construction),
* every instant is taken exactly once, by the first step at or after it,
* selected steps, hence sample times, strictly increase,
* after the march reaches T = anchor + j h, K(j) = floor((T - anchor) rate) + 1 instants
  have been taken.

TOLERANCE counts a step that precedes an instant by less than a millionth of a step as at
the instant: where instants and steps are commensurate (the defaults: 28 steps a sample)
rounding then cannot move a sample to the next step. When the rate exceeds the step rate
several instants share one step, which is published once.
"""
from __future__ import annotations

import math

import numpy as np

TOLERANCE = 1e-6
"""In steps: a step this close before an instant is at it."""
MANY = 16
"""Instants from which :meth:`Sampler.select` works in arrays (a loop costs fewer below)."""


class Sampler:
    """The first step at or after each instant ``anchor + k / rate``, k = 0, 1, ...

    Offer every step of the march once, in order, with :meth:`select`; it returns the
    positions of the offered steps that are samples. ``taken`` is the number of instants
    covered so far. :meth:`restart` begins new instants (a new rate) at a new anchor; a
    step at or before the last sample is never selected again.
    """

    def __init__(self, rate: float, anchor: float):
        self.last = -math.inf          # time of the last selected step
        self.restart(rate, anchor)

    def restart(self, rate: float, anchor: float) -> None:
        """Instants ``anchor + k / rate`` from k = 0 on."""
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"rate must be finite and > 0, got {rate!r}")
        self.rate = float(rate)
        self.anchor = float(anchor)
        self.taken = 0

    def instant(self, k):
        """Simulated time of instant ``k`` (an int, or an array of them)."""
        return self.anchor + k / self.rate

    def covered(self, start: float, step: float, j: int) -> int:
        """K(j): how many instants lie at or before step ``j`` of the segment that begins
        at ``start`` with step length ``step``."""
        return math.floor((start - self.anchor + (j + TOLERANCE) * step) * self.rate) + 1

    def select(self, start: float, step: float, first: int, count: int) -> list[int]:
        """Positions (0 .. count-1, in order) of the samples among steps
        ``first .. first+count-1`` of the segment (step j at ``start + step * j``).

        K is evaluated near each sample only (its step estimated from the instant, then
        moved to the first step whose K exceeds it), so a piece costs its samples, not its
        steps; from MANY instants on, all at once in arrays (the same operations, so the
        same positions).
        """
        if count <= 0:
            return []
        last = first + count - 1
        end = self.covered(start, step, last)
        if end - self.taken >= MANY:
            return self._select_many(start, step, first, last, end)
        positions, instant = [], self.taken
        while instant < end:         # the first step j >= first with K(j) > instant
            guess = math.ceil(((instant / self.rate) - (start - self.anchor)) / step - TOLERANCE)
            j = min(max(first, guess), last)
            while j > first and self.covered(start, step, j - 1) > instant:
                j -= 1
            count_j = self.covered(start, step, j)
            while count_j <= instant:
                j += 1
                count_j = self.covered(start, step, j)
            if start + step * j > self.last:
                positions.append(j - first)
                self.last = start + step * j
            instant = count_j
        self.taken = max(self.taken, end)
        return positions

    def _select_many(self, start: float, step: float, first: int, last: int,
                     end: int) -> list[int]:
        """:meth:`select` for the instants ``taken .. end - 1`` together: each instant's
        step is the first j >= first with K(j) > k; a step is published once, and not at
        all when it is no later than the last sample."""
        def covered(j):
            return np.floor((start - self.anchor + (j + TOLERANCE) * step) * self.rate) + 1

        k = np.arange(self.taken, end)
        j = np.clip(np.ceil(((k / self.rate) - (start - self.anchor)) / step - TOLERANCE),
                    first, last).astype(np.int64)
        # the estimate is the step, but for rounding: moved as the loop moves it
        while (down := (j > first) & (covered(j - 1) > k)).any():
            j[down] -= 1
        while (up := covered(j) <= k).any():
            j[up] += 1
        t = start + step * j          # instants that share a step: its time once
        keep = t > np.maximum(self.last, np.concatenate(([self.last], t[:-1])))
        if keep.any():
            self.last = float(t[keep][-1])
        self.taken = max(self.taken, end)
        return (j[keep] - first).tolist()
