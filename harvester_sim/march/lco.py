"""Limit cycles by the paper's block march (Section 4, MODEL.md 4 "NFOM march").

All cases march together, one block of ``block_steps`` Heun steps at a time, each block
recording the largest pitch amplitude max|alpha| (alpha of the reconstructed full state).
After each block a case is

* decayed when max|alpha| < ``floor``, or when A is stable (max Re eig < 0; A_r for a
  reduced model) and the block maximum fell;
* converged when it changed by less than ``tol`` (relative) from the previous block;
* unconverged when it reaches ``max_blocks`` undecided (reported with its growth rate).

Decided cases leave the batch, so they stop costing time. A case that ends on a cycle
is measured on its last block (:func:`.measure.measure_cycle`): the block is re-marched
from its saved start with recording on, which reproduces it bit for bit and keeps the
memory of a large batch at one state per case. A converged cycle whose peaks or cycle
lengths alternate is reported as "period-two".
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model.parameters import check_real
from ..model.system import PolynomialSystem
from . import initial_state
from .kernel import advance, step_operators
from .measure import PERIOD_TWO_TOL, measure_cycle

STATUSES = ("converged", "decayed", "unconverged", "period-two")
LCO_KEYS = ("status", "alpha_deg", "xi", "delta_deg", "v", "period", "omega", "mean_power",
            "mean_power_ref", "growth_rate", "blocks")
_MEASURED = LCO_KEYS[1:9]
_RECORD_CHUNK = 8  # cases re-marched with recording at once (20000 x 15 x 8 B each)


@dataclass
class LcoResult:
    """Outcome of the block march of one case.

    Measured values (alpha_deg, xi, delta_deg, v, period, omega, mean_power,
    mean_power_ref, crest_factor) are None when the case decayed. ``growth_rate`` is
    max Re eig of the system's linear operator; ``blocks`` the blocks marched;
    ``history`` {"t", "x"} (times and full states of the last block) with keep_history.
    """

    status: str
    growth_rate: float
    blocks: int
    alpha_deg: float | None = None
    xi: float | None = None
    delta_deg: float | None = None
    v: float | None = None
    period: float | None = None
    omega: float | None = None
    mean_power: float | None = None
    mean_power_ref: float | None = None
    crest_factor: float | None = None
    cycles: int | None = None
    info: dict = field(default_factory=dict)
    history: dict | None = None

    def as_dict(self) -> dict:
        """The ``lco`` JSON keys, plus crest_factor, cycles and the case description."""
        out = {key: getattr(self, key) for key in LCO_KEYS}
        out["crest_factor"] = self.crest_factor
        out["cycles"] = self.cycles
        for key in ("model", "treatment", "basis", "u_ref", "u_star", "mounting", "chi", "r"):
            if key in self.info:
                out[key] = self.info[key]
        return out


def _options(dt, block_steps, tol, max_blocks, floor):
    dt = check_real("dt", dt, positive=True)
    for name, value in (("block_steps", block_steps), ("max_blocks", max_blocks)):
        if isinstance(value, bool) or int(value) != value or value < 2:
            raise ValueError(f"{name} must be an integer >= 2, got {value!r}")
    tol = check_real("tol", tol, positive=True)
    floor = check_real("floor", floor, nonnegative=True)
    return dt, int(block_steps), tol, int(max_blocks), floor


def find_lco(system: PolynomialSystem, x0=None, **options) -> LcoResult:
    """The block march of one case; see :func:`find_lcos` for the options."""
    return find_lcos([system], None if x0 is None else np.asarray(x0, dtype=float)[None],
                     **options)[0]


def find_lcos(systems: list[PolynomialSystem], x0=None, *, dt: float = 0.05,
              block_steps: int = 20000, tol: float = 1e-3, max_blocks: int = 40,
              floor: float = 1e-9, keep_history: bool = False,
              period_two_tol: float = PERIOD_TWO_TOL, backend: str | None = None,
              progress=None) -> list[LcoResult]:
    """Limit cycles of many cases in one batched block march (paper Section 4).

    Parameters
    ----------
    systems : PolynomialSystem cases of equal state dimension (NFOM or NROM).
    x0 : (b, n) initial states in system coordinates; None for the paper's
        initial condition (alpha = 1e-3 rad, projected for a reduced model).
    dt, block_steps : Heun step and block length (0.05 and 20000, i.e. 1000 tau).
    tol : relative change of the block maximum of |alpha| that counts as converged.
    max_blocks : the cap after which a case is unconverged.
    floor : amplitude below which a case has decayed.
    keep_history : keep the last block's times and full states in ``history``.
    period_two_tol : relative alternation of peaks/cycle lengths flagged period-two.
    progress : optional callback progress(decided, total), called after each block.
    """
    dt, block_steps, tol, max_blocks, floor = _options(dt, block_steps, tol, max_blocks, floor)
    systems = list(systems)
    ops = step_operators(systems, dt)
    b = len(systems)
    if x0 is None:
        x = np.array([initial_state(s) for s in systems])
    else:
        x = np.array(x0, dtype=float)
        if x.shape != (b, ops.n) or not np.all(np.isfinite(x)):
            raise ValueError(f"x0 must be finite with shape ({b}, {ops.n}), got {x.shape}")
    growth = np.array([np.linalg.eigvals(s.a).real.max() for s in systems])
    results: list[LcoResult | None] = [None] * b
    previous = np.full(b, np.nan)
    active = np.arange(b)
    for block in range(1, max_blocks + 1):
        start = x[active].copy()
        peaks, _ = advance(ops, active, x, block_steps, backend=backend)
        prev = previous[active]
        status = np.full(active.size, "", dtype=object)
        if block > 1:
            status[np.abs(peaks - prev) < tol * prev] = "converged"
            status[(growth[active] < 0.0) & (peaks < prev)] = "decayed"
        status[peaks < floor] = "decayed"
        if block == max_blocks:
            status[status == ""] = "unconverged"
        previous[active] = peaks
        done = status != ""
        for i in np.flatnonzero(done & (status == "decayed")):
            c = active[i]
            results[c] = LcoResult("decayed", growth[c], block, info=dict(systems[c].info))
        cycle = np.flatnonzero(done & (status != "decayed"))
        for lo in range(0, cycle.size, _RECORD_CHUNK):
            chunk = cycle[lo:lo + _RECORD_CHUNK]
            _measure_block(ops, systems, active[chunk], start[chunk], status[chunk], block,
                           block_steps, dt, growth, keep_history, period_two_tol, backend,
                           results)
        active = active[~done]
        if progress is not None:
            progress(b - active.size, b)
        if active.size == 0:
            break
    return results


def _measure_block(ops, systems, cases, start, status, block, block_steps, dt, growth,
                   keep_history, period_two_tol, backend, results):
    """Re-march the last block of ``cases`` from ``start`` with recording, and measure it."""
    x = np.zeros((ops.size, ops.n))
    x[cases] = start
    _, samples = advance(ops, cases, x, block_steps, record_every=1, backend=backend)
    t = dt * ((block - 1) * block_steps + np.arange(1, block_steps + 1))
    for j, c in enumerate(cases):
        system = systems[c]
        x_full = system.reconstruct(samples[:, j])
        info = system.info
        mounting = info.get("mounting", "plunge" if system.full_dim == 15 else "none")
        m = measure_cycle(t, x_full, chi=info.get("chi", 0.0), r=info.get("r", 1.0),
                          mounting=mounting, period_two_tol=period_two_tol, refine=False)
        res = LcoResult(status[j], growth[c], block, info=dict(info))
        if m is not None:
            if res.status == "converged" and m["period_two"]:
                res.status = "period-two"
            for key in _MEASURED + ("crest_factor", "cycles"):
                setattr(res, key, m[key])
        if keep_history:
            res.history = {"t": t, "x": x_full}
        results[c] = res
