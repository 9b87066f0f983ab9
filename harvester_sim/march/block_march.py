"""Limit cycles by the paper's block march (Section 4; doc/model.md section 5, "NFOM march").

All cases march together, one block of ``block_steps`` Heun steps at a time, each block
recording the largest pitch amplitude max|alpha| (alpha of the reconstructed full state).
After each block a case is

* decayed when max|alpha| < ``floor``, or when A is stable (max Re eig < 0; A_r for a
  reduced model) and the block maximum fell, and fell as A decays (to at most
  DECAY_SLACK x exp(max Re eig x block) of the last: every decay of the paper's cases,
  but not the fall from a transient onto a cycle beside a stable rest state);
* converged when it changed by less than ``tol`` (relative) from the previous block;
* unconverged when it reaches ``max_blocks`` undecided (reported with its growth rate).

Decided cases leave the batch, so they stop costing time. A case that ends on a cycle
is measured on its last block (:func:`.measure.measure_cycle`): the block is re-marched
from its saved start with recording on, which reproduces it bit for bit and keeps the
memory of a large batch at one state per case. A converged cycle whose per-cycle peaks or
cycle lengths alternate (:func:`.cycles.alternates`) is reported as "period-two".

Each step stays inside Heun's stability region (:mod:`.stability`): before the march
and after every block, the step is checked against the spectrum of A and of the
Jacobian at the block's amplitude; a case whose dt is outside it marches m sub-steps of
dt / m per step (the blocks, the output grid and every case of the paper, at m = 1,
unchanged), and a block whose amplitude outgrew its m is marched again with more.
``strict=True`` (the paper's integrator exactly) raises StabilityError instead. A case
that cannot be marched stably is "diverged"; a status that contradicts the linear
growth rate (decayed although A grows, a cycle although A is stable) carries a
``warning``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.parameters import check_real
from ..model.system import ALPHA, CASE_KEYS, Case, PolynomialSystem, V
from .initial import initial_state
from .kernel import advance, step_operators
from .measure import PERIOD_TWO_TOL, measure_cycle
from .stability import (
    DIVERGED,
    StabilityError,
    StepGuard,
    march_stable,
    needs_alpha_only,
    spring_amplitude,
)

LCO_KEYS = ("status", "alpha_deg", "xi", "delta_deg", "v", "period", "omega", "mean_power",
            "mean_power_ref", "growth_rate", "blocks")
MEASURED_KEYS = LCO_KEYS[1:9]
"""The measured (numeric) keys of an estimate: amplitudes, period, omega, mean powers."""
_RECORD_CHUNK = 8  # cases re-marched with recording at once (20000 x 15 x 8 B each)
DECAY_SLACK = 10.0
"""A block maximum falling to more than this x A's slowest decay over a block is not a decay."""
PAPER_MEASURE_STEPS = 400
"""A block recorded at fewer steps a cycle than this is measured refined (measure_cycle's
``refine``), not by its largest sample (the paper's, exact to 1 - cos(pi / steps))."""


@dataclass
class LcoResult:
    """Outcome of the block march of one case.

    Measured values (alpha_deg, xi, delta_deg, v, period, omega, mean_power,
    mean_power_ref, crest_factor) are None when the case decayed. ``growth_rate`` is
    max Re eig of the system's linear operator; ``blocks`` the blocks marched;
    ``substeps`` the most Heun sub-steps per step the march needed (1: dt as asked);
    ``warning`` says why a status is doubtful (None when it is not); ``case`` the
    system's :class:`~harvester_sim.model.system.Case`; ``history`` {"t", "x"} (times
    and full states of the last block) with keep_history.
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
    substeps: int = 1
    warning: str | None = None
    case: Case | None = None
    history: dict | None = None

    def as_dict(self) -> dict:
        """The ``lco`` JSON keys, plus crest_factor, cycles, substeps, warning and the case
        description."""
        out = {key: getattr(self, key) for key in LCO_KEYS}
        for key in ("crest_factor", "cycles", "substeps", "warning"):
            out[key] = getattr(self, key)
        if self.case is not None:
            out.update(self.case.as_dict(CASE_KEYS))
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
    """The block march of one case (paper Section 4).

    Parameters
    ----------
    system : PolynomialSystem
        The case, NFOM or NROM.
    x0 : array_like, optional
        Initial state in the system's coordinates; None for the paper's initial condition.
    **options
        The options of :func:`find_lcos` (dt, block_steps, tol, max_blocks, floor,
        keep_history, strict, ...).

    Returns
    -------
    LcoResult
        The status (converged, period-two, decayed, unconverged, diverged) and, on a
        cycle, its measurement.

    Examples
    --------
    >>> from harvester_sim.march import find_lco
    >>> from harvester_sim.model import nfom
    >>> result = find_lco(nfom(7.0))
    >>> result.status, result.blocks, round(result.alpha_deg, 4), round(result.period, 2)
    ('converged', 3, 3.0015, 74.31)
    """
    return find_lcos([system], None if x0 is None else np.asarray(x0, dtype=float)[None],
                     **options)[0]


def find_lcos(systems: list[PolynomialSystem], x0=None, *, dt: float = 0.05,
              block_steps: int = 20000, tol: float = 1e-3, max_blocks: int = 40,
              floor: float = 1e-9, keep_history: bool = False,
              period_two_tol: float = PERIOD_TWO_TOL, strict: bool = False,
              backend: str | None = None, progress=None) -> list[LcoResult]:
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
    strict : march Heun at exactly ``dt`` (the paper's integrator): raise
        StabilityError (a ValueError) with the reason where dt is outside Heun's
        stability region, instead of sub-stepping.
    progress : optional callback progress(decided, total), called after each block.
    """
    dt, block_steps, tol, max_blocks, floor = _options(dt, block_steps, tol, max_blocks, floor)
    systems = list(systems)
    ops = _Operators(systems, dt)
    b = len(systems)
    if x0 is None:
        x = np.array([initial_state(s) for s in systems])
    else:
        x = np.array(x0, dtype=float)
        if x.shape != (b, ops.n) or not np.all(np.isfinite(x)):
            raise ValueError(f"x0 must be finite with shape ({b}, {ops.n}), got {x.shape}")
    growth = np.array([np.linalg.eigvals(s.a).real.max() for s in systems])
    guards = [StepGuard(s, dt, strict=strict) for s in systems]
    m = np.array([g.substeps(spring_amplitude(s, xc)) for g, s, xc in zip(guards, systems, x)])
    batched = np.array([needs_alpha_only(s) for s in systems])
    most = m.copy()
    results: list[LcoResult | None] = [None] * b
    previous = np.full(b, np.nan)
    active = np.arange(b)
    for block in range(1, max_blocks + 1):
        start = x[active].copy()
        used = m[active].copy()
        peaks = np.full(active.size, np.nan)
        for mm in np.unique(used):
            rows = np.flatnonzero((used == mm) & batched[active])
            if rows.size:
                peaks[rows], _ = advance(ops.at(mm), active[rows], x, block_steps * mm,
                                         backend=backend)
        marched, failed = {}, {}
        for i, c in enumerate(active):
            if batched[c] and np.isfinite(peaks[i]) and np.all(np.isfinite(x[c])):
                # strict: raises when need > 1
                need = guards[c].substeps(peaks[i], span=block_steps * dt)
                if need <= used[i]:
                    m[c] = need
                    continue
            try:          # the block outgrew its sub-steps (or a spring not on alpha): again
                x[c], samples, used[i] = march_stable(systems[c], start[i], block_steps, dt,
                                                      guards[c], backend=backend)
            except StabilityError as exc:
                if strict:
                    raise
                failed[c] = str(exc)
                continue
            if samples.shape[0] < block_steps:
                failed[c] = (f"the state left |x| <= {DIVERGED:g} at tau = "
                             f"{dt * ((block - 1) * block_steps + samples.shape[0]):.2f} with "
                             "every step inside Heun's stability region (and at twice the "
                             "sub-steps): the model's own growth")
                continue
            marched[c] = samples
            peaks[i] = float(np.abs(samples @ _alpha_row(systems[c])).max())
            m[c] = guards[c].m
        most[active] = np.maximum(most[active], used)
        prev = previous[active]
        status = np.full(active.size, "", dtype=object)
        if block > 1:
            status[np.abs(peaks - prev) < tol * prev] = "converged"
            # falling as a stable A decays it, not merely falling (onto a cycle beside a
            # stable rest state, say): x DECAY_SLACK its slowest mode's decay over a block
            linear = np.exp(growth[active] * block_steps * dt) * DECAY_SLACK
            status[(growth[active] < 0.0) & (peaks < prev) & (peaks <= linear * prev)] = "decayed"
        status[peaks < floor] = "decayed"
        status[[i for i, c in enumerate(active) if c in failed]] = "diverged"
        if block == max_blocks:
            status[status == ""] = "unconverged"
        previous[active] = peaks
        done = status != ""
        for i in np.flatnonzero(done & np.isin(status, ("decayed", "diverged"))):
            c = active[i]
            results[c] = LcoResult(status[i], growth[c], block, substeps=int(most[c]),
                                   warning=failed.get(c), case=systems[c].case)
        cycle = np.flatnonzero(done & ~np.isin(status, ("decayed", "diverged")))
        for mm in np.unique(used[cycle]) if cycle.size else ():
            same = cycle[used[cycle] == mm]
            for lo in range(0, same.size, _RECORD_CHUNK):
                chunk = same[lo:lo + _RECORD_CHUNK]
                _measure_block(ops, systems, active[chunk], start[chunk], status[chunk], block,
                               block_steps, dt, int(mm), growth, keep_history, period_two_tol,
                               backend, results, marched)
        for c in active[done]:
            results[c].substeps = int(most[c])
            results[c].warning = results[c].warning or _contradiction(results[c])
        active = active[~done]
        if progress is not None:
            progress(b - active.size, b)
        if active.size == 0:
            break
    return results


class _Operators:
    """The kernel's step operators of every case at dt / m, built for each m when needed."""

    def __init__(self, systems, dt):
        self.systems, self.dt = systems, dt
        self._by_m = {1: step_operators(systems, dt)}
        self.n, self.size = self._by_m[1].n, self._by_m[1].size

    def at(self, m: int):
        if m not in self._by_m:
            self._by_m[m] = step_operators(self.systems, self.dt / m)
        return self._by_m[m]


def _alpha_row(system: PolynomialSystem) -> np.ndarray:
    """alpha of the full state as a row on the system's coordinates."""
    return np.eye(system.n)[ALPHA] if system.basis is None else system.basis[ALPHA]


def _contradiction(res: LcoResult) -> str | None:
    """A warning where the status contradicts the linear growth rate."""
    if res.status == "decayed" and res.growth_rate > 0:
        return (f"decayed although the linear operator grows (max Re eig = "
                f"{res.growth_rate:+.4g}): the start amplitude is below the floor")
    if res.status in ("converged", "period-two") and res.growth_rate < 0:
        return (f"a limit cycle although the linear operator is stable (max Re eig = "
                f"{res.growth_rate:+.4g}): a subcritical cycle, beside the stable rest state")
    return None


def _measure_block(ops, systems, cases, start, status, block, block_steps, dt, m, growth,
                   keep_history, period_two_tol, backend, results, marched):
    """Re-march the last block of ``cases`` (m sub-steps a step) from ``start`` with
    recording, or take the block's samples where it was marched case by case, and
    measure it."""
    again = np.array([c not in marched for c in cases], dtype=bool)
    x = np.zeros((ops.size, ops.n))
    x[cases[again]] = start[again]
    _, samples = advance(ops.at(m), cases[again], x, block_steps * m, record_every=m,
                         backend=backend)
    column = np.cumsum(again) - 1
    t = dt * ((block - 1) * block_steps + np.arange(1, block_steps + 1))
    for j, c in enumerate(cases):
        system = systems[c]
        if system.case is None:
            raise ValueError("measuring a limit cycle needs the system's case (mounting, chi, "
                             "r): build it with nfom() or nrom()")
        case = system.case
        x_full = system.reconstruct(marched[c] if c in marched else samples[:, column[j]])
        ref = x_full[:, V] if case.mounting != "none" else x_full[:, ALPHA]
        ups = np.count_nonzero((ref[:-1] < 0.0) & (ref[1:] >= 0.0))
        m_ = measure_cycle(t, x_full, chi=case.chi, r=case.r, mounting=case.mounting,
                           period_two_tol=period_two_tol,
                           refine=ups > 0 and block_steps / ups < PAPER_MEASURE_STEPS)
        res = LcoResult(status[j], growth[c], block, case=case)
        if m_ is not None:
            if res.status == "converged" and m_["period_two"]:
                res.status = "period-two"
            for key in MEASURED_KEYS + ("crest_factor", "cycles"):
                setattr(res, key, m_[key])
        if keep_history:
            res.history = {"t": t, "x": x_full}
        results[c] = res
