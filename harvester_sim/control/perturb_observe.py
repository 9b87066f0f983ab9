"""Maximum-power-point tracking on the load r by perturb and observe (ROS-free).

The settled mean power P(r) of the harvester has one maximum in r and is flat around it
(plunge, chi = 1, U* = 7: P(r* (1 -+ 10 %)) is 0.44 % and 0.36 % below P(r*), and P stays
within 0.1 % of P(r*) only for r within about 5 % of r*; ``harvester-sim optimum-load``).
A tracker therefore has to compare powers that differ by a few 1e-4, which it can do only
on settled cycles. Two pieces:

* :class:`PerturbObserve`, the search, in x = ln r. Each probe moves r from the best r
  found so far by a factor e^(+-step). A probe that raised the power becomes the best r
  and the search goes on in the same direction; one that did not reverses the direction.
  Each probe leaves a known worse r behind, and a probe never goes more than half-way to
  a known worse r, so once the optimum is bracketed (a worse r on both sides) every
  reversal multiplies the step by ``shrink`` (down to ``min_step``). When no probe of at
  least ``min_step`` is left on either side, a worse r lies within 2 ``min_step`` on both
  sides (or the best r is that close to an end of the range): the search holds the best
  r, converged, and the optimum is within 2 ``min_step`` of it.
* :class:`Tracker`, the settle criterion in front of it. It reads the harvester's running
  limit-cycle estimates (:class:`Estimate`, the sim node's ``lco`` status) and passes one
  mean power per commanded r to the search: the first estimate whose case keys show that r,
  that is settled, and that was taken at least ``settle_cycles`` of its own periods after
  the command. While it holds, a change of the case (U*, chi, mounting), of r by someone
  else, or of the held power by more than ``retrack_tol`` starts a new search from the r
  it holds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

CASE_KEYS = ("u_star", "chi", "mounting")
"""The keys of an estimate that, with r, say which harvester it measured."""


def _positive(name: str, value, high: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            0.0 < value <= high) or math.isnan(value):
        raise ValueError(f"{name} must be a number in (0, {high:g}], got {value!r}")
    return float(value)


class PerturbObserve:
    """Perturb-and-observe search for the r of largest power in [low, high].

    Use: :attr:`r` is the load to measure next; :meth:`observe` takes the settled power
    measured there and returns the next r. The first observation of a search is the
    power where it starts. ``converged`` is True when the search holds its best r.
    ``step`` (initial), ``min_step`` are lengths in ln r; ``shrink`` in (0, 1).
    """

    def __init__(self, r: float, low: float, high: float, *, step: float = 0.3,
                 min_step: float = 0.02, shrink: float = 0.5):
        low, high = float(low), float(high)
        if not (0.0 <= low < high) or math.isnan(high):
            raise ValueError(f"the range of r must satisfy 0 <= low < high, got [{low}, {high}]")
        if not low <= r <= high or r <= 0.0:
            raise ValueError(f"r = {r!r} is not inside [{low:g}, {high:g}]")
        self.low, self.high = low, high
        self.x_low = math.log(low) if low > 0.0 else -math.inf
        self.x_high = math.log(high)
        self.configure(step=step, min_step=min_step, shrink=shrink)
        self.direction = 1
        self.evaluations = 0
        self.restart(r)

    def configure(self, *, step: float | None = None, min_step: float | None = None,
                  shrink: float | None = None) -> None:
        """Change the step rule (``step`` applies from the next restart)."""
        step = self.initial_step if step is None else _positive("step", step)
        min_step = self.min_step if min_step is None else _positive("min_step", min_step)
        shrink = self.shrink if shrink is None else _positive("shrink", shrink, 1.0)
        if shrink >= 1.0:
            raise ValueError(f"shrink must be < 1, got {shrink!r}")
        if min_step > step:
            raise ValueError(f"min_step ({min_step:g}) must not exceed step ({step:g})")
        self.initial_step, self.min_step, self.shrink = step, min_step, shrink

    def restart(self, r: float | None = None) -> None:
        """Search again from ``r`` (default the best r), forgetting every power measured."""
        if r is not None:
            self.best_x = min(max(math.log(r), self.x_low), self.x_high)
        self.best_power: float | None = None
        self.worse = {-1: None, 1: None}     # nearest known worse x on each side of best_x
        self.step = self.initial_step
        self.target_x = self.best_x
        self.converged = False

    @property
    def r(self) -> float:
        """The load to measure next (the best r once converged)."""
        return self._r(self.target_x)

    @property
    def best_r(self) -> float:
        """The load r of the best point seen so far."""
        return self._r(self.best_x)

    def _r(self, x: float) -> float:
        # exp(log(high)) can exceed high by one ulp: the range is closed, keep r inside
        return min(max(math.exp(x), self.low), self.high)

    def observe(self, power: float) -> float:
        """The settled mean power measured at :attr:`r`; returns the next r."""
        if isinstance(power, bool) or not isinstance(power, (int, float)) or not math.isfinite(power):
            raise ValueError(f"power must be a finite number, got {power!r}")
        self.evaluations += 1
        if self.best_power is None or self.target_x == self.best_x:
            self.best_power = float(power)           # where the search stands
        elif power > self.best_power:                # keep going: the old best is behind
            self.worse[-self.direction] = self.best_x
            self.best_x, self.best_power = self.target_x, float(power)
        else:
            self._reverse()
        self._next()
        return self.r

    def refuse(self) -> float:
        """The load :attr:`r` cannot be set: count it as worse; returns the next r."""
        if self.target_x != self.best_x:
            self._reverse()
            self._next()
        return self.r

    def _reverse(self) -> None:
        self.worse[self.direction] = self.target_x
        self.direction = -self.direction
        if self.worse[self.direction] is not None:      # bracketed: the step shrinks
            self.step = max(self.step * self.shrink, self.min_step)

    def _reach(self, direction: int) -> float:
        """How far the next probe from the best r goes in ``direction`` (in ln r)."""
        reach = self.step
        wall = self.worse[direction]
        if wall is not None:
            reach = min(reach, 0.5 * abs(wall - self.best_x))
        bound = self.x_high if direction > 0 else self.x_low
        return min(reach, abs(bound - self.best_x))

    def _next(self) -> None:
        for _ in range(2):
            reach = self._reach(self.direction)
            if reach >= self.min_step:
                self.target_x = min(max(self.best_x + self.direction * reach, self.x_low),
                                    self.x_high)
                return
            self.direction = -self.direction
        self.converged = True
        self.target_x = self.best_x


@dataclass(frozen=True)
class Estimate:
    """One running limit-cycle estimate of the harvester (the sim node's ``lco`` status).

    ``tau`` when it was taken, the case it belongs to (``r`` and ``case`` = (u_star, chi,
    mounting)), ``settled``, and the measurement: ``mean_power`` and ``period`` (in tau),
    None before the first whole cycle.
    """

    tau: float
    r: float
    case: tuple
    settled: bool
    mean_power: float | None = None
    period: float | None = None

    @classmethod
    def from_values(cls, values: Mapping[str, str]) -> Estimate:
        """From the key/value strings of an ``lco`` DiagnosticStatus; ValueError when the
        case keys (tau, r, u_star, chi, mounting) are missing or malformed."""
        try:
            tau, r = float(values["tau"]), float(values["r"])
            case = (float(values["u_star"]), float(values["chi"]), str(values["mounting"]))
        except (KeyError, ValueError) as exc:
            raise ValueError(f"not a limit-cycle estimate of the harvester ({exc!r})") from None

        def number(key):
            try:
                x = float(values[key])
            except (KeyError, ValueError):
                return None
            return x if math.isfinite(x) else None
        return cls(tau, r, case, values.get("settled") == "true", number("mean_power"),
                   number("period"))


def same_r(a: float, b: float) -> bool:
    """The r an estimate reports is the r that was set (a double, printed exactly)."""
    return math.isclose(a, b, rel_tol=1e-12)


class Tracker:
    """Feeds :class:`PerturbObserve` with the settled powers of the harvester's estimates.

    ``r``, ``low``, ``high``: the target's r and its declared range. :meth:`update` takes
    each :class:`Estimate` and returns the r to set now (or None); :meth:`refused` is
    called when the target refused that r. An estimate counts only when

    * its case is the case the search runs on, and its r is the r last commanded (before
      the change lands, estimates still show the old r: they are skipped);
    * it is settled and has a mean power and a period;
    * it was taken at least ``settle_cycles`` periods (in tau) after the command: the
      change lands after the estimate that caused it, so that estimate's tau is the lower
      bound the wait starts from.

    While searching, one such estimate is taken per command; while holding, every one is
    compared with the held power.
    """

    def __init__(self, r: float, low: float, high: float, *, step: float = 0.3,
                 min_step: float = 0.02, shrink: float = 0.5, settle_cycles: float = 15.0,
                 retrack_tol: float = 5e-3):
        self.search = PerturbObserve(r, low, high, step=step, min_step=min_step, shrink=shrink)
        self.settle_cycles = _positive("settle_cycles", settle_cycles)
        self.retrack_tol = _positive("retrack_tol", retrack_tol)
        self.commanded = float(r)
        self.previous = float(r)
        self.applied = False     # an estimate has shown the commanded r
        self.since = -math.inf   # tau the settle wait counts from
        self.case: tuple | None = None
        self.tau: float | None = None
        self.power: float | None = None      # the last settled power taken
        self.taken = 0                       # estimates taken
        self.searches = 0

    def configure(self, *, settle_cycles: float | None = None, retrack_tol: float | None = None,
                  **step_rule) -> None:
        """Change the settle criterion, the retrack tolerance or the step rule."""
        if settle_cycles is not None:
            self.settle_cycles = _positive("settle_cycles", settle_cycles)
        if retrack_tol is not None:
            self.retrack_tol = _positive("retrack_tol", retrack_tol)
        if step_rule:
            self.search.configure(**step_rule)

    @property
    def state(self) -> str:
        """waiting (no estimate yet), searching, or holding (converged, at the best r)."""
        if self.case is None:
            return "waiting"
        return "holding" if self.search.converged and self.applied else "searching"

    def update(self, estimate: Estimate) -> float | None:
        """Take one estimate; returns the r to set now, or None."""
        self.tau = estimate.tau
        if estimate.case != self.case:                    # first estimate, or U*/chi/mounting
            self.case = estimate.case
            self._search_from(estimate)
            return None
        if not same_r(estimate.r, self.commanded):
            if self.applied:                              # someone else set r
                self._search_from(estimate)
            return None                                   # (else from before the change)
        self.applied = True
        if not (estimate.settled and estimate.mean_power is not None
                and estimate.period is not None
                and estimate.tau >= self.since + self.settle_cycles * estimate.period):
            return None
        power = self.power = estimate.mean_power
        self.taken += 1
        if self.search.converged:
            if abs(power - self.search.best_power) <= self.retrack_tol * abs(self.search.best_power):
                return None
            self.search.restart()                         # the optimum moved
            self.searches += 1
        return self._command(self.search.observe(power), estimate.tau)

    def refused(self) -> float | None:
        """The target refused the last r (it keeps the one before); the next r, or None."""
        self.commanded, self.applied = self.previous, True
        return self._command(self.search.refuse(), self.tau)

    def _search_from(self, estimate: Estimate) -> None:
        """A new search from the r the estimate shows; the change happened before it."""
        self.search.restart(estimate.r)
        self.searches += 1
        self.commanded = self.previous = estimate.r
        self.applied, self.since = True, estimate.tau

    def _command(self, r: float, tau: float) -> float | None:
        if same_r(r, self.commanded):
            return None
        self.previous, self.commanded = self.commanded, r
        self.applied, self.since = False, tau
        return r
