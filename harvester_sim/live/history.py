"""The states the running limit-cycle estimate reads: remembered a block at a time.

ROS-free. The live march marches blocks of steps ahead and hands them out a tick at a
time; what it remembers of a block (every ``stride``-th state) is staged once, when the
block is marched, and each hand-out only commits how many of those states are now
remembered. The history is one contiguous buffer per model, so the estimate reads views
of it, and its cycle count (:attr:`History.cycles`) follows the remembered states one by
one: a cycle is complete once the newest upward zero crossing of the reference column
(of any model: they march in lockstep) has SETTLE_SAMPLES remembered states from it on.
"""
from __future__ import annotations

import numpy as np

SETTLE_SAMPLES = 12
"""Remembered states after a new crossing before the estimate reads its cycle: more than
the crossing's and the peaks' interpolants (8 and 9 samples) and the window's margin use."""


class History:
    """Remembered times (tau) and full states of each model, oldest first.

    Parameters
    ----------
    models : the model names.
    width : columns of a full state.

    Examples
    --------
    >>> import numpy as np
    >>> h = History(["nfom"], width=1)
    >>> tau = np.arange(60.0)                   # an upward crossing at tau = 5
    >>> h.stage(tau, {"nfom": np.sin(2 * np.pi * (tau - 5) / 40)[:, None]},
    ...         first=0, stride=1, reference=0)
    >>> h.commit(16); len(h), h.after, h.cycles  # 11 states from the crossing on
    (16, 11, 0)
    >>> h.commit(17); h.cycles
    1
    """

    def __init__(self, models, width: int = 15):
        self.models, self.width = tuple(models), width
        self._tau = np.empty(0)
        self._full = {name: np.empty((0, width)) for name in self.models}
        self.clear()

    def clear(self) -> None:
        """Forget every state."""
        self.start = self.end = 0        # the remembered states are rows start .. end - 1
        self.cycles = 0                  # completed cycles remembered
        self.after: int | None = None    # remembered states from the newest crossing on
        # the staged block: its rows remembered, the buffer row of the first, and per
        # staged state the cycles and the states after the newest crossing once remembered
        self._staged: tuple = (range(0), 0, [], [])

    def __len__(self) -> int:
        return self.end - self.start

    @property
    def tau(self) -> np.ndarray:
        """Times of the remembered states (a view)."""
        return self._tau[self.start:self.end]

    def full(self, name: str) -> np.ndarray:
        """Full states of model ``name`` (a view, rows as :attr:`tau`)."""
        return self._full[name][self.start:self.end]

    def forget_before(self, tau: float) -> None:
        """Forget the states older than ``tau``."""
        self.start += int(np.searchsorted(self._tau[self.start:self.end], tau))

    def stage(self, tau: np.ndarray, full: dict[str, np.ndarray], *, first: int,
              stride: int, reference: int) -> None:
        """The states of a block of steps (``tau`` (n,), ``full`` model -> (n, width)) that
        are remembered once handed out: rows ``first``, ``first + stride``, ...; replaces
        what was staged before. ``reference``: the column whose upward zero crossings
        delimit the cycles."""
        rows = range(first, len(tau), stride)
        self._reserve(len(rows))
        at = slice(self.end, self.end + len(rows))
        self._tau[at] = tau[first::stride]
        for name in self.models:
            self._full[name][at] = full[name][first::stride]
        cycles, after = self._count(at, reference)
        self._staged = (rows, at.start, cycles.tolist(), after.tolist())   # ints: per tick

    def commit(self, handed: int) -> None:
        """The first ``handed`` rows of the staged block are handed out: the states staged
        among them are remembered."""
        rows, start, cycles, after = self._staged
        k = 0 if handed <= rows.start else min(len(rows), -(-(handed - rows.start) // rows.step))
        if k > self.end - start:
            self.end = start + k
            self.cycles, self.after = cycles[k - 1], after[k - 1]
            if self.after < 0:
                self.after = None

    def _count(self, at: slice, reference: int) -> tuple[np.ndarray, np.ndarray]:
        """Per staged state (rows ``at`` of the buffers): the cycle count and the states
        from the newest crossing on (-1: no crossing yet) once it is remembered."""
        n = at.stop - at.start
        crossed = np.zeros(n, dtype=bool)
        joined = at.start > self.start       # the newest remembered state precedes the block
        for name in self.models:
            y = self._full[name][at.start - joined:at.stop, reference]
            crossed[1 - joined:] |= (y[:-1] < 0.0) & (y[1:] >= 0.0)
        index = np.arange(n)
        newest = np.maximum.accumulate(np.where(crossed, index, -1))
        carried = -1 if self.after is None else self.after + 1
        after = np.where(newest >= 0, index - newest + 1,
                         carried + index if carried >= 0 else -1)
        return self.cycles + np.cumsum(after == SETTLE_SAMPLES), after

    def _reserve(self, count: int) -> None:
        """Room for ``count`` states after the remembered ones: forgotten rows are dropped
        first, then the buffers double."""
        if self.end + count <= self._tau.size:
            return
        live = slice(self.start, self.end)
        size = max(2 * (self.end - self.start + count), 1024)
        for name in self.models:
            grown = np.empty((size, self.width))
            grown[:live.stop - live.start] = self._full[name][live]
            self._full[name] = grown
        grown = np.empty(size)
        grown[:live.stop - live.start] = self._tau[live]
        self._tau = grown
        self.start, self.end = 0, live.stop - live.start

